//! Seeded synthetic training samples: random crops, clouds and model points of the right
//! shapes for a network, which is all the bench and the trainers' tests need.

use pam_infer::model::PoseNetConfig;
use pam_infer::pipeline::PixelBox;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use scenes::glam::{DQuat, DVec3};

use crate::data::{PoseSample, SampleSource};

/// Three [`synthetic_sample`]s (40x80 crops, 30 model points, seeds 0-2), the second of a
/// symmetric object: the trainers' tests' batch.
#[cfg(test)]
pub(crate) fn synthetic_batch(net: &PoseNetConfig) -> Vec<PoseSample> {
    (0..3)
        .map(|seed| {
            let mut s = synthetic_sample(net, [40, 80], 30, seed);
            s.symmetric = seed == 1;
            s
        })
        .collect()
}

/// A random training sample for `net`, from `seed`: a `crop_hw` crop of normalised colour
/// (standard normal values), N distinct crop pixels (with repeats only when N exceeds the
/// crop), a cloud 75-85 cm in front of the camera, M model points in a 10 cm cube and their
/// image under a random rotation and a translation of 80 cm along z, metres; an asymmetric
/// object of class 0.
pub fn synthetic_sample(
    net: &PoseNetConfig,
    crop_hw: [usize; 2],
    model_points: usize,
    seed: u64,
) -> PoseSample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [h, w] = crop_hw;
    let n = net.num_points;
    let mut choose: Vec<u32> = if n <= h * w {
        rand::seq::index::sample(&mut rng, h * w, n)
            .into_iter()
            .map(|c| c as u32)
            .collect()
    } else {
        (0..n)
            .map(|_| rng.random_range(0..(h * w) as u32))
            .collect()
    };
    choose.sort_unstable();
    // The mapping of pam-infer's `network_crop`: the scaled pixel each point falls in.
    let sh = ((h as f64 * net.crop_scale).round() as usize).max(1);
    let sw = ((w as f64 * net.crop_scale).round() as usize).max(1);
    let network_choose = choose
        .iter()
        .map(|&c| {
            let (r, col) = (c as usize / w, c as usize % w);
            let r2 = ((r as f64 * net.crop_scale) as usize).min(sh - 1);
            let c2 = ((col as f64 * net.crop_scale) as usize).min(sw - 1);
            (r2 * sw + c2) as u32
        })
        .collect();
    let image = (0..3 * sh * sw)
        .map(|_| StandardNormal.sample(&mut rng))
        .collect();
    let points_m = (0..n)
        .map(|_| {
            [
                rng.random_range(-0.05..0.05),
                rng.random_range(-0.05..0.05),
                rng.random_range(0.75..0.85),
            ]
        })
        .collect();
    let model_points_m: Vec<[f32; 3]> = (0..model_points)
        .map(|_| [(); 3].map(|_| rng.random_range(-0.05..0.05)))
        .collect();
    let q: [f64; 4] = [(); 4].map(|_| StandardNormal.sample(&mut rng));
    let rotation = DQuat::from_xyzw(q[0], q[1], q[2], q[3]).normalize();
    let t_m = DVec3::new(0.0, 0.0, 0.8);
    let target_m = model_points_m
        .iter()
        .map(|m| {
            let p = rotation * DVec3::from(m.map(f64::from)) + t_m;
            p.as_vec3().to_array()
        })
        .collect();
    PoseSample {
        image,
        image_hw: [sh, sw],
        network_choose,
        crop: PixelBox::new(0, h as u32, 0, w as u32),
        choose,
        points_m,
        model_points_m,
        target_m,
        translation_noise_m: [0.0; 3],
        class: 0,
        symmetric: false,
        obj_id: 1,
        source: SampleSource {
            frame: format!("synthetic (seed {seed})"),
            instance: 0,
        },
    }
}
