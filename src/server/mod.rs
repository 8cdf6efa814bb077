//! The axum server over the library core.
