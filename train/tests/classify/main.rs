//! Classification training: accuracy metrics, augmentation, the smoothed loss, configs, a
//! PointNet that learns three synthetic shapes, a run that resumes exactly, and the benchmark.

mod augment;
mod bench;
mod cloudset;
mod common;
mod config;
mod loss;
mod metrics;
mod run;
mod training;
