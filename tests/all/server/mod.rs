//! The server's integration tests: every endpoint through the router (`oneshot`), the bad
//! inputs of each with their exact status and field, the job system, downloads, the
//! OpenAPI document against real responses, and a real process over TCP.
//!
//! Run with `cargo test --test all server::`.

mod availability;
mod budget;
mod calibrate;
mod common;

mod compute;
mod design_simulation;
mod download;
mod errors;
mod fuzz;
mod guard;
mod guard_origin;
mod identify;
mod integral;
mod jobs;
mod live;
mod openapi;
mod openapi_patch;
mod output;
mod pages;
mod registry;
mod registry_numbers;
mod robot;
mod robustness;
mod segment_modes;
mod tcp;
