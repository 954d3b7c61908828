//! pam-train's data pipeline tests, linked as one binary (each test binary links all of burn).

#[path = "../../../scenes/tests/common/mod.rs"]
mod common;

mod augment;
mod fixtures;
mod jitter;
mod loader;
mod real;
mod rendered;
mod sample;
