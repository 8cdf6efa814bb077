//! The page's static files are compiled into the binary (`src/server/pages.rs`): rebuild
//! when a file is added to or removed from `static/`, not only when one changes.
fn main() {
    println!("cargo:rerun-if-changed=static");
}
