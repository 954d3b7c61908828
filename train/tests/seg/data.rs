//! Epoch order, the validation subset, augmentation and batching.

use std::collections::BTreeSet;

use burn::prelude::*;
use image::{Rgb, RgbImage};
use pam_infer::segmentation::LabelMap;
use pam_train::seg::SegAugmentConfig;
use pam_train::seg::data::{
    SegSample, Stream, augment, epoch_order, random_crop, stream_rng, to_batches, validation_subset,
};

#[test]
fn epochs_visit_every_frame_once_before_any_twice() {
    let order = epoch_order(10, None, 7, 1);
    assert_eq!(order.iter().copied().collect::<BTreeSet<_>>().len(), 10);
    assert_eq!(order, epoch_order(10, None, 7, 1), "seeded");
    assert_ne!(
        order,
        epoch_order(10, None, 7, 2),
        "each epoch its own order"
    );
    assert_ne!(
        order,
        epoch_order(10, None, 8, 1),
        "each seed its own order"
    );
    let long = epoch_order(4, Some(10), 7, 1);
    assert_eq!(long.len(), 10);
    for round in long.chunks(4).filter(|c| c.len() == 4) {
        assert_eq!(round.iter().copied().collect::<BTreeSet<_>>().len(), 4);
    }
    assert_eq!(epoch_order(10, Some(3), 7, 1), order[..3].to_vec());
}

#[test]
fn validation_is_the_same_subset_every_time() {
    let a = validation_subset(50, Some(8), 3);
    assert_eq!(a.len(), 8);
    assert!(a.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(a, validation_subset(50, Some(8), 3));
    assert_eq!(validation_subset(5, Some(8), 3), vec![0, 1, 2, 3, 4]);
    assert_eq!(validation_subset(5, None, 3).len(), 5);
}

/// A sample whose red channel encodes the label (label * 40) and whose green channel encodes
/// the pixel position, so that any misalignment of image and labels shows.
fn coded_sample(w: u32, h: u32) -> SegSample {
    let labels: Vec<u8> = (0..w * h).map(|i| (i % 5) as u8).collect();
    let rgb = RgbImage::from_fn(w, h, |u, v| {
        let l = labels[(v * w + u) as usize];
        Rgb([l * 40, (v * w + u) as u8, 0])
    });
    SegSample::new(rgb, LabelMap::new(w, h, labels).unwrap()).unwrap()
}

#[test]
fn flips_move_image_and_labels_together_and_take_all_four_forms() {
    let (w, h) = (5u32, 3u32);
    let original = coded_sample(w, h);
    let aug = SegAugmentConfig::new();
    let mut seen = BTreeSet::new();
    for seed in 0..40 {
        let mut s = original.clone();
        augment(&mut s, &aug, &mut stream_rng(seed, Stream::Augment, 1, 0));
        // Which flip was it? The green channel at (0, 0) names the source pixel.
        let src = u32::from(s.rgb.get_pixel(0, 0).0[1]);
        let (su, sv) = (src % w, src / w);
        let form = (su == w - 1, sv == h - 1);
        seen.insert(form);
        for v in 0..h {
            for u in 0..w {
                let ou = if form.0 { w - 1 - u } else { u };
                let ov = if form.1 { h - 1 - v } else { v };
                assert_eq!(s.rgb.get_pixel(u, v), original.rgb.get_pixel(ou, ov));
                assert_eq!(s.labels.get(u, v), original.labels.get(ou, ov));
            }
        }
    }
    assert_eq!(
        seen.len(),
        4,
        "none, horizontal, vertical and both: {seen:?}"
    );
    let mut off = original.clone();
    augment(
        &mut off,
        &SegAugmentConfig::new().with_flips(false),
        &mut stream_rng(1, Stream::Augment, 1, 0),
    );
    assert_eq!(off, original);
}

/// A crop cuts image and labels at one position, reaches every position where it fits, is
/// the same for the same stream, and keeps a side the sample is too small for whole.
#[test]
fn crops_cut_image_and_labels_together_at_every_position() {
    let (w, h) = (7u32, 5u32);
    let original = coded_sample(w, h);
    let mut corners = BTreeSet::new();
    for pos in 0..200 {
        let mut rng = stream_rng(3, Stream::Crop, 1, pos);
        let c = random_crop(&original, [4, 2], &mut rng);
        assert_eq!(c.size(), (4, 2));
        let src = u32::from(c.rgb.get_pixel(0, 0).0[1]);
        let (x, y) = (src % w, src / w);
        corners.insert((x, y));
        for v in 0..2 {
            for u in 0..4 {
                assert_eq!(c.rgb.get_pixel(u, v), original.rgb.get_pixel(x + u, y + v));
                assert_eq!(c.labels.get(u, v), original.labels.get(x + u, y + v));
            }
        }
        let again = random_crop(&original, [4, 2], &mut stream_rng(3, Stream::Crop, 1, pos));
        assert_eq!(again, c, "seeded");
    }
    // (7 - 4 + 1) x (5 - 2 + 1) positions, each reached.
    assert_eq!(corners.len(), 16, "{corners:?}");
    let tall = random_crop(&original, [4, 64], &mut stream_rng(3, Stream::Crop, 1, 0));
    assert_eq!(
        tall.size(),
        (4, h),
        "a side longer than the sample keeps the sample's"
    );
    let whole = random_crop(&original, [64, 64], &mut stream_rng(3, Stream::Crop, 1, 0));
    assert_eq!(whole, original);
}

/// ColorJitter changes the colours and never the labels; the same stream gives the same image.
#[test]
fn color_jitter_changes_colours_not_labels() {
    let (w, h) = (16u32, 12u32);
    let original = SegSample::new(
        RgbImage::from_fn(w, h, |u, v| Rgb([(u * 15) as u8, (v * 20) as u8, 90])),
        LabelMap::new(w, h, (0..w * h).map(|i| (i % 3) as u8).collect()).unwrap(),
    )
    .unwrap();
    let aug = SegAugmentConfig::new()
        .with_flips(false)
        .with_color_jitter(true);
    let jittered = |seed: u64| {
        let mut s = original.clone();
        augment(&mut s, &aug, &mut stream_rng(seed, Stream::Augment, 1, 0));
        s
    };
    let (a, b) = (jittered(4), jittered(5));
    for s in [&a, &b] {
        assert_eq!(s.labels, original.labels);
        assert_ne!(s.rgb, original.rgb, "the colours must change");
    }
    assert_ne!(a.rgb, b.rgb, "another stream, another jitter");
    assert_eq!(jittered(4), a, "the same stream, the same image");
}

#[test]
fn pixel_noise_has_the_asked_spread() {
    let (w, h) = (100u32, 100u32);
    let mut s = SegSample::new(
        RgbImage::from_pixel(w, h, Rgb([128, 128, 128])),
        LabelMap::new(w, h, vec![0; (w * h) as usize]).unwrap(),
    )
    .unwrap();
    let aug = SegAugmentConfig::new()
        .with_flips(false)
        .with_pixel_noise_sigma(5.0);
    augment(&mut s, &aug, &mut stream_rng(2, Stream::Augment, 1, 0));
    let values: Vec<f64> = s.rgb.iter().map(|&v| f64::from(v)).collect();
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    // 30000 values: the sample mean is within 0.1 and the spread within 0.1 of the truth
    // (rounding to integers adds 1/12 to the variance).
    assert!((mean - 128.0).abs() < 0.1, "mean {mean}");
    assert!((sd - (25.0f64 + 1.0 / 12.0).sqrt()).abs() < 0.1, "sd {sd}");
}

#[test]
fn batches_group_images_by_size_and_pad_to_32() {
    let device = Device::default();
    let samples = vec![
        coded_sample(40, 20),
        coded_sample(33, 32),
        coded_sample(40, 20),
    ];
    let batches = to_batches(&samples, &device);
    assert_eq!(batches.len(), 2);
    assert_eq!(batches[0].images.dims(), [2, 3, 32, 64]);
    assert_eq!(batches[0].labels.dims(), [2, 20, 40]);
    assert_eq!(batches[0].size, (40, 20));
    assert_eq!(batches[0].pixels(), 1600);
    assert_eq!(batches[1].images.dims(), [1, 3, 32, 64]);
    assert_eq!(batches[1].labels.dims(), [1, 32, 33]);
    let labels: Vec<i64> = batches[0]
        .labels
        .clone()
        .into_data()
        .iter::<i64>()
        .collect();
    let expected: Vec<i64> = samples[0]
        .labels
        .labels
        .iter()
        .chain(&samples[2].labels.labels)
        .map(|&l| i64::from(l))
        .collect();
    assert_eq!(labels, expected);
}
