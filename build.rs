//! The page's static files and the docs are compiled into the binary
//! (`src/server/pages.rs`): rebuild when a file is added to or removed from `static/` or
//! `docs/`, not only when one changes.
fn main() {
    println!("cargo:rerun-if-changed=static");
    println!("cargo:rerun-if-changed=docs");
}
