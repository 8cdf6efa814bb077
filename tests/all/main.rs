//! Every integration test but the browser's, in one binary: one link instead of seven, and
//! one process whose tests run in parallel. Run one area with a path filter, e.g.
//! `cargo test --release --test all robot::thesis_experiments -- --nocapture`.
//!
//! The browser test (`tests/browser.rs`) stays its own binary so its page timings are not
//! taken while this binary's tests load the machine.

mod calibrate;
mod identify;
mod optimize;
mod qp;
mod robot;
mod robustness;
#[cfg(feature = "cli")]
mod server;
mod shaping;
mod shaping_reference;
mod standalone;
mod types;
