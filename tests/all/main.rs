//! Every integration test but the browser's, in one binary: one link instead of seven, and
//! one process whose tests run in parallel. Run one area with a path filter, e.g.
//! `cargo test --release --test all robot::thesis_experiments -- --nocapture`.
//!
//! The browser test (`tests/browser.rs`) stays its own binary so its page timings are not
//! taken while this binary's tests load the machine.

mod budget;
mod calibrate;
mod identify;
mod integral;
mod json;
mod modal;
mod optimize;
mod progress;
mod qp;
mod robot;
mod robustness;
#[cfg(feature = "cli")]
mod server;
mod shaping;
mod shaping_reference;
mod standalone;
mod table;
mod types;

/// `cmdshape ARGS` with `body` on its standard input.
#[cfg(feature = "cli")]
pub fn cli_with_stdin(args: &[&str], body: &str) -> std::process::Output {
    use std::io::Write;
    use std::process::{Command, Stdio};
    let mut child = Command::new(cmdshape_tests::binary())
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(body.as_bytes())
        .unwrap();
    child.wait_with_output().unwrap()
}
