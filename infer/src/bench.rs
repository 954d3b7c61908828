//! `pam-infer bench`: latency per object of the estimator + refinement iterations, on fixed
//! random inputs (the weights do not change the cost), for the full-size and CPU-sized
//! networks. The figure includes reading the outputs back and the host-side pose maths, i.e.
//! what one object costs a caller of the pipeline once its crop and points are prepared.

use std::time::Instant;

use burn::prelude::*;
use burn::tensor::Distribution;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::model::{PoseNet, PoseNetConfig, PoseRefineNet};
use crate::poses::{best_hypotheses, refine};
use crate::weights::named::trainable_params;

/// Which network size to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NetSize {
    /// DenseFusion's widths with PAM (Layout A, r = 16).
    Full,
    /// The CPU-sized configuration ([`PoseNetConfig::cpu`]).
    Cpu,
}

impl NetSize {
    pub fn config(self, num_points: usize, num_objects: usize) -> PoseNetConfig {
        match self {
            NetSize::Full => PoseNetConfig::new(num_points, num_objects),
            NetSize::Cpu => PoseNetConfig::cpu(num_points, num_objects),
        }
    }
}

/// What to measure.
#[derive(Debug, Clone)]
pub struct BenchConfig {
    pub points: Vec<usize>,
    /// Crop height and width in pixels (before the network's crop scale).
    pub crop_hw: [usize; 2],
    pub sizes: Vec<NetSize>,
    pub refine_iterations: usize,
    pub warmup: usize,
    pub repeats: usize,
    /// Object classes of the heads (LineMod: 13).
    pub num_objects: usize,
    pub seed: u64,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            points: vec![500, 1000],
            crop_hw: [120, 160],
            sizes: vec![NetSize::Full, NetSize::Cpu],
            refine_iterations: 2,
            warmup: 2,
            repeats: 10,
            num_objects: 13,
            seed: 0,
        }
    }
}

/// One measured configuration.
#[derive(Debug, Clone, Serialize)]
pub struct BenchResult {
    pub config: NetSize,
    pub points: usize,
    pub crop_hw: [usize; 2],
    pub refine_iterations: usize,
    /// Median over the repeats.
    pub ms_per_object: f64,
    pub ms_min: f64,
    pub ms_max: f64,
    pub estimator_params: usize,
    pub refiner_params: usize,
}

/// The whole report; `ms_per_object` repeats the first result's median.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub ms_per_object: f64,
    pub backend: String,
    pub threads: usize,
    pub results: Vec<BenchResult>,
}

struct Inputs {
    image: Tensor<4>,
    points: Tensor<3>,
    cloud: Vec<[f32; 3]>,
    choose: Tensor<2, Int>,
    obj: Tensor<1, Int>,
}

fn inputs(config: &PoseNetConfig, crop_hw: [usize; 2], seed: u64, device: &Device) -> Inputs {
    let n = config.num_points;
    let h = (crop_hw[0] as f64 * config.crop_scale).round() as usize;
    let w = (crop_hw[1] as f64 * config.crop_scale).round() as usize;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let cloud: Vec<[f32; 3]> = (0..n)
        .map(|_| {
            [
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(0.75..0.85),
            ]
        })
        .collect();
    let mut choose: Vec<i32> = (0..n)
        .map(|_| rng.random_range(0..(h * w) as i32))
        .collect();
    choose.sort_unstable();
    device.seed(seed);
    Inputs {
        image: Tensor::random([1, 3, h, w], Distribution::Normal(0.0, 500.0), device),
        points: Tensor::from_data(
            TensorData::new(
                cloud.iter().flatten().copied().collect::<Vec<f32>>(),
                [1, n, 3],
            ),
            device,
        ),
        cloud,
        choose: Tensor::from_data(TensorData::new(choose, [1, n]), device),
        obj: Tensor::from_data(TensorData::new(vec![0i32], [1]), device),
    }
}

fn one_object(est: &PoseNet, refiner: &PoseRefineNet, x: &Inputs, iterations: usize) -> f64 {
    let out = est.forward(
        x.image.clone(),
        x.points.clone(),
        x.choose.clone(),
        x.obj.clone(),
    );
    let (pose, _) = best_hypotheses(&out, &[&x.cloud])[0];
    let history = refine(
        refiner,
        &[&x.cloud],
        out.embedding,
        x.obj.clone(),
        &[pose],
        iterations,
    );
    history.last().map_or(pose.t_m.z, |p| p[0].t_m.z)
}

/// Runs every (size, points) pair on `device`.
pub fn run_bench(config: &BenchConfig, device: &Device, backend: &str) -> BenchReport {
    let mut results = Vec::new();
    for &size in &config.sizes {
        for &n in &config.points {
            let net = size.config(n, config.num_objects);
            device.seed(config.seed);
            // As `PoseEstimator::load` prepares it.
            let est = net.init(device).for_inference();
            let refiner = net.matching_refiner().init(device);
            let x = inputs(&net, config.crop_hw, config.seed, device);
            for _ in 0..config.warmup {
                std::hint::black_box(one_object(&est, &refiner, &x, config.refine_iterations));
            }
            let mut times: Vec<f64> = (0..config.repeats.max(1))
                .map(|_| {
                    let start = Instant::now();
                    std::hint::black_box(one_object(&est, &refiner, &x, config.refine_iterations));
                    start.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            times.sort_by(f64::total_cmp);
            results.push(BenchResult {
                config: size,
                points: n,
                crop_hw: config.crop_hw,
                refine_iterations: config.refine_iterations,
                ms_per_object: times[times.len() / 2],
                ms_min: times[0],
                ms_max: times[times.len() - 1],
                estimator_params: trainable_params(&est),
                refiner_params: trainable_params(&refiner),
            });
        }
    }
    BenchReport {
        ms_per_object: results.first().map_or(0.0, |r| r.ms_per_object),
        backend: backend.to_string(),
        threads: rayon::current_num_threads(),
        results,
    }
}

impl BenchReport {
    /// A Markdown table.
    pub fn to_table(&self) -> String {
        let mut s = format!(
            "backend {}, {} threads; estimator + refinement iterations, per object\n\n\
             | config | points | crop | iterations | ms/object (median) | min | max | params (est. + ref.) |\n\
             |---|---|---|---|---|---|---|---|\n",
            self.backend, self.threads
        );
        for r in &self.results {
            s += &format!(
                "| {:?} | {} | {}x{} | {} | {:.1} | {:.1} | {:.1} | {:.2} M + {:.2} M |\n",
                r.config,
                r.points,
                r.crop_hw[0],
                r.crop_hw[1],
                r.refine_iterations,
                r.ms_per_object,
                r.ms_min,
                r.ms_max,
                r.estimator_params as f64 / 1e6,
                r.refiner_params as f64 / 1e6
            );
        }
        s
    }
}
