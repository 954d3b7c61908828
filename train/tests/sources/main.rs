//! The frame sources beyond BOP splits: YCB-Video's and LineMod's native layouts (real frames
//! from the shared data) and frames rendered on the fly, linked as one binary (each test
//! binary links all of burn).

#[path = "../../../scenes/tests/common/mod.rs"]
mod common;

mod bop_export;
mod linemod;
mod online;
mod support;
mod ycbv;
