//! Results as tables: the CSV writer and the non-finite check.

mod finite;
mod writer;
