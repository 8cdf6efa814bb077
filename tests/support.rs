//! What the test binaries share: where the repository and the `cmdshape` binary are.

use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The repository's root: this package's directory, `tests`, without its last component
/// (a path without `..`, which a WebDriver upload refuses).
pub const ROOT: &str = parent(env!("CARGO_MANIFEST_DIR"));

const fn parent(dir: &str) -> &str {
    let bytes = dir.as_bytes();
    let mut end = bytes.len();
    while end > 1 && bytes[end - 1] != b'/' && bytes[end - 1] != b'\\' {
        end -= 1;
    }
    match std::str::from_utf8(bytes.split_at(end - 1).0) {
        Ok(root) => root,
        Err(_) => panic!("CARGO_MANIFEST_DIR is not UTF-8"),
    }
}

/// The `cmdshape` binary of the profile these tests were built with: `cargo test` at the
/// repository's root builds it for its own test (`tests/cli.rs`), in the directory above
/// the test binaries' `deps`. A binary older than a source it is built from is refused, so
/// a run of one test binary after an edit does not test the binary before it.
pub fn binary() -> PathBuf {
    let exe = std::env::current_exe().expect("the test binary's path");
    let dir = exe
        .parent()
        .and_then(Path::parent)
        .expect("the test binary is in target/<profile>/deps");
    let bin = dir.join(format!("cmdshape{}", std::env::consts::EXE_SUFFIX));
    let built = std::fs::metadata(&bin).and_then(|m| m.modified());
    let Ok(built) = built else {
        panic!("{} is missing: {REBUILD}", bin.display());
    };
    let sources =
        ["src", "static", "templates", "docs"].map(|name| newest(&Path::new(ROOT).join(name)));
    if let Some(source) = sources.into_iter().flatten().max_by_key(|(time, _)| *time)
        && source.0 > built
    {
        panic!(
            "{} is older than {}: {REBUILD}",
            bin.display(),
            source.1.display()
        );
    }
    bin
}

const REBUILD: &str = "build it with `cargo build --release` (`cargo test --release` at the \
    repository's root builds it first, a run of `--test all` alone does not)";

/// The most recently modified file under `path`, with its time.
fn newest(path: &Path) -> Option<(SystemTime, PathBuf)> {
    let meta = std::fs::metadata(path).ok()?;
    if meta.is_file() {
        return Some((meta.modified().ok()?, path.to_path_buf()));
    }
    std::fs::read_dir(path)
        .ok()?
        .flatten()
        .filter_map(|entry| newest(&entry.path()))
        .max_by_key(|(time, _)| *time)
}
