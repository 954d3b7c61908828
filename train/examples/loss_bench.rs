//! Times `estimator_loss` / `refiner_loss` forward + backward on flex autodiff, on random
//! inputs of N hypotheses and M model points, ADD then ADD-S.
//! `cargo run -p pam-train --example loss_bench -- N M [reps]`
//!
//! In the dev profile the ADD-S figures are dominated by the k-d tree queries, which kiddo's
//! generics compile into this crate at its opt-level (0 unless the workspace profile sets one).

use std::time::Instant;

use burn::prelude::*;
use pam_infer::model::PoseOutput;
use pam_train::loss::{estimator_loss, refiner_loss};

fn random(shape: [usize; 3], lo: f64, hi: f64, device: &Device) -> Tensor<3> {
    Tensor::random(shape, burn::tensor::Distribution::Uniform(lo, hi), device)
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let (n, m, reps) = (args[0], args[1], *args.get(2).unwrap_or(&3));
    let device = Device::flex().autodiff();
    device.seed(1);
    let points = random([1, n, 3], -0.05, 0.05, &device) + 0.7;
    let model = random([1, m, 3], -0.06, 0.06, &device);
    let target = random([1, m, 3], -0.06, 0.06, &device) + 0.7;
    for symmetric in [false, true] {
        for rep in 0..reps {
            let out = PoseOutput {
                rotation: random([1, n, 4], -1.0, 1.0, &device).require_grad(),
                translation: random([1, n, 3], -0.01, 0.01, &device).require_grad(),
                confidence: random([1, n, 1], 0.1, 0.9, &device).require_grad(),
                embedding: Tensor::zeros([1, 1, n], &device),
            };
            let start = Instant::now();
            let loss = estimator_loss(
                &out,
                points.clone(),
                model.clone(),
                target.clone(),
                0.015,
                symmetric,
            );
            let value: f32 = loss.loss.clone().into_scalar();
            let forward = start.elapsed();
            let grads = loss.loss.backward();
            let g = out
                .rotation
                .grad(&grads)
                .unwrap()
                .sum()
                .into_scalar::<f32>();
            let total = start.elapsed();
            println!(
                "estimator N={n} M={m} symmetric={symmetric} rep {rep}: forward {:.1} ms, forward+backward {:.1} ms (loss {value:.4}, sum grad {g:.3e})",
                forward.as_secs_f64() * 1e3,
                total.as_secs_f64() * 1e3
            );
        }
        for rep in 0..reps {
            let q = Tensor::<2>::random(
                [1, 4],
                burn::tensor::Distribution::Uniform(-1.0, 1.0),
                &device,
            )
            .require_grad();
            let t = Tensor::<2>::random(
                [1, 3],
                burn::tensor::Distribution::Uniform(-0.01, 0.01),
                &device,
            )
            .require_grad();
            let start = Instant::now();
            let loss = refiner_loss(
                q.clone(),
                t,
                model.clone(),
                target.clone() - 0.7,
                points.clone(),
                symmetric,
            );
            let grads = loss.loss.backward();
            let _ = q.grad(&grads).unwrap().into_data();
            println!(
                "refiner M={m} symmetric={symmetric} rep {rep}: forward+backward {:.2} ms",
                start.elapsed().as_secs_f64() * 1e3
            );
        }
    }
}
