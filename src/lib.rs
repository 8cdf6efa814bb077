//! cmdshape: a workbench for command shaping.
//!
//! - [`shaping`]: bases, spectra, the design methods and comparators (docs/method.md §1–§3, §5).
//! - [`robot`]: the flexible-joint robot, its controller and the vibration metrics
//!   (docs/method.md §4).
//! - [`study`]: ρ studies — sweeps over several methods, optionally simulated, and the ρ that
//!   best meets a target (`POST /api/sweep`).
//! - [`robustness`]: Monte-Carlo robustness of commands over model uncertainty, run whole or
//!   in shards (`POST /api/robustness`, `cmdshape robustness`, `cmdshape batch`).
//! - [`identify`]: modes and damping from a measured record, and commands scored on a
//!   measured spectrum (docs/method.md §7).
//! - [`calibrate`]: a printer's input shaper from its resonance test, as Klipper's
//!   `calibrate_shaper` chooses it, and a custom shaper fitted to the measured spectrum
//!   (docs/calibrate.md).
//! - [`modal`]: a plant of N damped modes driven by a command, integrated exactly
//!   (docs/method.md §7).
//! - [`optimize`]: a command's coefficients optimised against the simulated robot
//!   (`POST /api/optimize`, docs/optimize.md).
//! - [`progress`]: the one progress and cancel type of every long computation and job.
//! - [`budget`]: what a request will cost, from its fields, before any work.
//! - [`table`]: every result as a table, written as CSV; the checked JSON writer.
//! - [`json`]: the JSON text of the requests and results the CLI reads and writes, compiled
//!   once, in the library.
//! - [`integral`]: integer request fields read from any integral JSON number (`20.0`).
//! - [`limits`]: every request field's range, the field errors, and [`limits::Valid`], the
//!   checked request the computations take.
//! - [`plant`]: the plant a simulation drives (the robot or a modal plant), and the
//!   simulation request of either.
//! - [`server`]: the REST API and the browser page over the core (feature `server`).
//!
//! Features, all on by default: `openapi` (the core's types derive their OpenAPI schemas),
//! `server` (with `openapi`) and `cli` (the `cmdshape` binary, with `server`). With
//! `default-features = false` the library is the core alone: no axum, tokio, hyper, askama,
//! tower-http or clap is built.

pub mod budget;
pub mod calibrate;
pub mod identify;
pub mod integral;
pub mod json;
pub mod limits;
pub mod modal;
mod named;
pub mod optimize;
pub mod plant;
pub mod progress;
pub mod robot;
pub mod robustness;
#[cfg(feature = "server")]
pub mod server;
pub mod shaping;
pub mod study;
pub mod table;
