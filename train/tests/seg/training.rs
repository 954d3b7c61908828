//! A network that learns: some eighty steps on one tiny frame fit it (the inference-mode
//! network, BatchNorm on running statistics, is what is scored).

use burn::prelude::*;
use image::{Rgb, RgbImage};
use pam_infer::model::segnet::SegNetConfig;
use pam_train::seg::data::frame_sample;
use pam_train::seg::{ClassMap, SegTrainer, SegTrainingConfig};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::common::{box_mask, frame, lock_device_rng};

#[test]
fn a_few_dozen_steps_fit_one_frame() {
    let _turn = lock_device_rng();
    let (w, h) = (64u32, 64u32);
    let red = [8, 8, 32, 32];
    let blue = [36, 30, 60, 50];
    let inside =
        |[x0, y0, x1, y1]: [u32; 4], u: u32, v: u32| (x0..x1).contains(&u) && (y0..y1).contains(&v);
    // Noisy grey background, a reddish and a bluish box (noisy too).
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        let n: i16 = rng.random_range(-30..30);
        let base: [i16; 3] = if inside(red, u, v) {
            [190, 70, 60]
        } else if inside(blue, u, v) {
            [60, 80, 190]
        } else {
            [120, 120, 120]
        };
        Rgb(base.map(|c| (c + n).clamp(0, 255) as u8))
    });
    let f = frame(
        rgb,
        vec![(1, box_mask(w, h, red)), (2, box_mask(w, h, blue))],
    );
    let sample = frame_sample(&f, &ClassMap::new(&[1, 2]).unwrap(), 1.0).unwrap();
    let background = sample.labels.count(0) as f64 / f64::from(w * h);
    assert!((0.6..0.8).contains(&background), "{background}");

    let config =
        SegTrainingConfig::new(SegNetConfig::new(3).with_width(8)).with_learning_rate(3e-3);
    let mut trainer = SegTrainer::new(&config, 1, &Device::default());
    let before = trainer.evaluate(std::slice::from_ref(&sample));
    let mut first = None;
    for _ in 0..80 {
        let stats = trainer.step(std::slice::from_ref(&sample), config.learning_rate);
        first.get_or_insert(stats.mean_loss());
    }
    let after = trainer.evaluate(std::slice::from_ref(&sample));
    let accuracy = after.confusion.overall_accuracy().unwrap();
    assert!(
        accuracy > background + 0.2,
        "pixel accuracy {accuracy} after 80 steps; all-background scores {background}"
    );
    assert!(
        after.mean_ce() < before.mean_ce() / 2.0,
        "validation CE {} -> {}",
        before.mean_ce(),
        after.mean_ce()
    );
    for k in 1..=2 {
        let iou = after.confusion.iou(k).unwrap();
        assert!(iou > 0.5, "class {k} IoU {iou}");
    }
    assert!(first.unwrap().is_finite());
}
