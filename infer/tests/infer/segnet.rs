//! DenseFusion's SegNet and the segmentation step: shapes, the max-unpool against hand-built
//! examples (values and gradients), padding and cropping of odd-sized frames, determinism, and
//! label-map masks.

use burn::prelude::*;
use burn::tensor::module::max_pool2d_with_indices;
use burn::tensor::ops::MaxPoolOptions;
use image::{Rgb, RgbImage};
use pam_infer::model::segnet::{SegNet, SegNetConfig, max_unpool2d};
use pam_infer::segmentation::{LabelMap, labels_from_logits, segment, segnet_input};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::max_abs_diff;

fn seeded_net(config: &SegNetConfig, seed: u64, device: &Device) -> SegNet {
    device.seed(seed);
    config.init(device)
}

fn random_image(width: u32, height: u32, seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    RgbImage::from_fn(width, height, |_, _| {
        Rgb([rng.random(), rng.random(), rng.random()])
    })
}

fn random_tensor(shape: [usize; 4], seed: u64, device: &Device) -> Tensor<4> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = shape.iter().product();
    let data: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    Tensor::from_data(TensorData::new(data, shape), device)
}

fn values(t: Tensor<4>) -> Vec<f32> {
    t.into_data().convert::<f32>().try_to_vec::<f32>().unwrap()
}

fn ints(t: Tensor<4, Int>) -> Vec<i64> {
    t.into_data().iter::<i64>().collect()
}

/// Two 4x4 channels whose 2x2 maxima sit at known places (maxima marked by hand below).
fn hand_built(device: &Device) -> Tensor<4> {
    #[rustfmt::skip]
    let data = vec![
        // Channel 0: maxima 5 at flat 1, 7 at 6, 9 at 8, 4 at 15.
        1.0, 5.0, 2.0, 0.0,
        3.0, 4.0, 7.0, 6.0,
        9.0, 0.0, 1.0, 2.0,
        8.0, 2.0, 3.0, 4.0,
        // Channel 1, all negative: maxima -1 at 0, -2 at 2, -1 at 9, -0.5 at 15.
        -1.0, -5.0, -2.0, -3.0,
        -3.0, -4.0, -7.0, -6.0,
        -9.0, -1.0, -1.5, -2.0,
        -8.0, -2.0, -3.0, -0.5,
    ];
    Tensor::from_data(TensorData::new(data, [1, 2, 4, 4]), device)
}

#[test]
fn logits_have_the_input_resolution_for_64x96() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let net = seeded_net(&SegNetConfig::new(3).with_width(4), 1, &device).valid();
    let logits = net.forward(random_tensor([2, 3, 64, 96], 2, &device));
    assert_eq!(logits.dims(), [2, 3, 64, 96]);
    assert!(values(logits).iter().all(|v| v.is_finite()));
    assert_eq!(net.num_classes(), 3);
}

#[test]
#[should_panic(expected = "multiples of 32")]
fn input_not_a_multiple_of_32_is_refused() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let net = seeded_net(&SegNetConfig::new(2).with_width(4), 13, &device);
    net.forward(Tensor::zeros([1, 3, 48, 64], &device));
}

#[test]
fn unpool_puts_the_maxima_back_where_they_were() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let (pooled, indices) =
        max_pool2d_with_indices(hand_built(&device), MaxPoolOptions::new([2, 2]));
    assert_eq!(
        values(pooled.clone()),
        vec![5.0, 7.0, 9.0, 4.0, -1.0, -2.0, -1.0, -0.5]
    );
    assert_eq!(ints(indices.clone()), vec![1, 6, 8, 15, 0, 2, 9, 15]);

    #[rustfmt::skip]
    let expected = vec![
        0.0, 5.0, 0.0, 0.0,
        0.0, 0.0, 7.0, 0.0,
        9.0, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 4.0,

        -1.0, 0.0, -2.0, 0.0,
        0.0, 0.0, 0.0, 0.0,
        0.0, -1.0, 0.0, 0.0,
        0.0, 0.0, 0.0, -0.5,
    ];
    let unpooled = max_unpool2d(pooled, indices, [4, 4]);
    assert_eq!(unpooled.dims(), [1, 2, 4, 4]);
    assert_eq!(values(unpooled), expected);
}

#[test]
fn unpool_follows_given_indices_per_batch_item_and_channel() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let x = Tensor::<4>::from_data(
        TensorData::new(
            vec![10.0f32, 20.0, 30.0, 40.0, 1.0, 2.0, 3.0, 4.0],
            [2, 1, 2, 2],
        ),
        &device,
    );
    // Item 0 scattered anywhere in its 4x4 plane; item 1 into its own plane, not item 0's.
    let idx = Tensor::<4, Int>::from_data(
        TensorData::new(vec![5i32, 2, 12, 11, 0, 3, 12, 15], [2, 1, 2, 2]),
        &device,
    );
    let out = values(max_unpool2d(x, idx, [4, 4]));
    let mut expected = vec![0.0f32; 32];
    for (flat, v) in [(5, 10.0), (2, 20.0), (12, 30.0), (11, 40.0)] {
        expected[flat] = v;
    }
    for (flat, v) in [(0, 1.0), (3, 2.0), (12, 3.0), (15, 4.0)] {
        expected[16 + flat] = v;
    }
    assert_eq!(out, expected);
}

#[test]
fn unpool_backward_on_autodiff() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default().autodiff();
    // d sum(unpool(p)) / dp = 1 for every pooled value.
    let (pooled, indices) =
        max_pool2d_with_indices(hand_built(&device), MaxPoolOptions::new([2, 2]));
    let p = pooled.detach().require_grad();
    let grads = max_unpool2d(p.clone(), indices, [4, 4]).sum().backward();
    let g = p.grad(&grads).expect("the unpool input has a gradient");
    assert_eq!(values(g), vec![1.0; 8]);

    // Through pool and unpool, the input's gradient is 1 exactly at the 2x2 maxima.
    let x = hand_built(&device).require_grad();
    let (pooled, indices) = max_pool2d_with_indices(x.clone(), MaxPoolOptions::new([2, 2]));
    let weights = random_tensor([1, 2, 4, 4], 3, &device);
    let grads = (max_unpool2d(pooled, indices, [4, 4]) * weights.clone())
        .sum()
        .backward();
    let g = values(x.grad(&grads).expect("the pool input has a gradient"));
    let w = values(weights);
    for (i, (&gi, &wi)) in g.iter().zip(&w).enumerate() {
        let at_max = [1, 6, 8, 15, 16, 18, 25, 31].contains(&i);
        assert_eq!(gi, if at_max { wi } else { 0.0 }, "element {i}");
    }
}

/// The skip-connected forward spelled out from the network's own layers: every encoder stage's
/// output before its pooling is added to the decoder's unpooled features of that stage.
fn linknet_forward(net: &SegNet, image: Tensor<4>) -> Tensor<4> {
    let mut x = image;
    let mut saved = Vec::new();
    for stage in &net.encoder {
        for block in stage {
            x = block.forward(x);
        }
        let [_, _, h, w] = x.dims();
        let (down, indices) = max_pool2d_with_indices(x.clone(), MaxPoolOptions::new([2, 2]));
        saved.push((x, indices, [h, w]));
        x = down;
    }
    for (stage, (features, indices, size)) in net.decoder.iter().zip(saved.into_iter().rev()) {
        x = max_unpool2d(x, indices, size) + features;
        for block in stage {
            x = block.forward(x);
        }
    }
    net.logits.forward(x)
}

#[test]
fn skip_connections_add_each_encoder_stage_to_its_decoder_stage() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let config = SegNetConfig::new(3).with_width(4);
    let plain = seeded_net(&config, 8, &device).valid();
    let linked = seeded_net(&config.clone().with_skip_connections(true), 8, &device).valid();
    let image = random_tensor([2, 3, 64, 96], 9, &device);
    let got = values(linked.forward(image.clone()));
    let expected = values(linknet_forward(&linked, image.clone()));
    let worst = max_abs_diff(&got, &expected);
    assert!(worst < 1e-4, "skip-connected logits differ by {worst}");
    // The same parameters without the skips give other logits: the option is not a no-op.
    let unlinked = values(plain.forward(image));
    let moved = max_abs_diff(&got, &unlinked);
    assert!(moved > 1e-3, "the skips change the logits by only {moved}");
}

#[test]
fn segnet_trains_on_autodiff() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default().autodiff();
    let net = seeded_net(&SegNetConfig::new(3).with_width(4), 4, &device);
    let logits = net.forward(random_tensor([2, 3, 32, 32], 5, &device));
    let weights = random_tensor([2, 3, 32, 32], 6, &device);
    let grads = (logits * weights).sum().backward();
    for (name, g) in [
        (
            "encoder.0.0.conv.weight",
            net.encoder[0][0].conv.weight.grad(&grads),
        ),
        (
            "decoder.2.1.conv.weight",
            net.decoder[2][1].conv.weight.grad(&grads),
        ),
        ("logits.weight", net.logits.weight.grad(&grads)),
    ] {
        let g = values(g.unwrap_or_else(|| panic!("{name} has no gradient")));
        assert!(g.iter().all(|v| v.is_finite()), "{name}");
        assert!(
            g.iter().any(|&v| v != 0.0),
            "{name} has an all-zero gradient"
        );
    }
}

#[test]
fn segnet_input_is_normalised_on_0_255_and_zero_padded() {
    let _rng = pam_infer::device_rng::lock();
    let mut rgb = RgbImage::new(70, 50);
    rgb.put_pixel(3, 2, Rgb([255, 128, 0]));
    let x = segnet_input(&rgb, &Device::default());
    assert_eq!(x.dims(), [1, 3, 64, 96]);
    let x = values(x);
    let plane = 64 * 96;
    let at = |c: usize, u: usize, v: usize| x[c * plane + v * 96 + u];
    let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-6 * b.abs().max(1.0);
    // (255 - 0.485) / 0.229, (128 - 0.456) / 0.224, (0 - 0.406) / 0.225.
    assert!(close(at(0, 3, 2), 1111.419214), "{}", at(0, 3, 2));
    assert!(close(at(1, 3, 2), 569.392857), "{}", at(1, 3, 2));
    assert!(close(at(2, 3, 2), -1.804444), "{}", at(2, 3, 2));
    // A black image pixel is -mean / std; padding (right of column 69, below row 49) is 0.
    assert!(close(at(0, 69, 49), -0.485 / 0.229));
    for c in 0..3 {
        assert_eq!(at(c, 70, 0), 0.0);
        assert_eq!(at(c, 95, 63), 0.0);
        assert_eq!(at(c, 0, 50), 0.0);
    }
}

#[test]
fn a_70x50_frame_gives_a_70x50_label_map_of_the_cropped_argmax() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let classes = 4;
    let net = seeded_net(&SegNetConfig::new(classes).with_width(4), 7, &device);
    let rgb = random_image(70, 50, 8);
    let map = segment(&net, 1.0, &rgb, &device);
    assert_eq!((map.width, map.height, map.labels.len()), (70, 50, 3500));

    // An independent argmax over the padded logits, reading the top-left 50 x 70.
    let logits = values(net.valid().forward(segnet_input(&rgb, &device)));
    let (pw, plane) = (96, 64 * 96);
    for v in 0..50 {
        for u in 0..70 {
            let score = |k: usize| logits[k * plane + v * pw + u];
            let best = (1..classes).fold(0, |b, k| if score(k) > score(b) { k } else { b });
            assert_eq!(
                map.get(u as u32, v as u32) as usize,
                best,
                "pixel ({u}, {v})"
            );
        }
    }
}

/// A network of input scale 0.5 segments the frame resized to half its size (bilinear) and
/// gives a map of the frame's size, read from those logits.
#[test]
fn a_half_scale_network_segments_the_frame_resized_to_half() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let net = seeded_net(&SegNetConfig::new(3).with_width(4), 21, &device);
    let rgb = random_image(140, 100, 22);
    let map = segment(&net, 0.5, &rgb, &device);
    assert_eq!((map.width, map.height), (140, 100));
    let small = image::imageops::resize(&rgb, 70, 50, image::imageops::FilterType::Triangle);
    let logits = net
        .valid()
        .forward(segnet_input(&small, &device))
        .slice(s![.., .., 0..50, 0..70]);
    assert_eq!(map, labels_from_logits(logits, 140, 100));
}

/// Frame pixel `u` reads logits `[1, 2, 1, 10]` at `(u + 0.5) / 2 - 0.5` (half-pixel
/// centres, edges clamped): for class 1 scoring `x - 1.8` against 0, the frame's first
/// class-1 pixel is `u = 5` (`u = 4` with corner-aligned sampling, `4 * 9 / 19 = 1.89`); along
/// the rows likewise.
#[test]
fn logits_are_resized_to_the_frame_at_pixel_centres() {
    let device = Device::default();
    let ramp = |threshold: f32| -> Vec<f32> { (0..10).map(|x| x as f32 - threshold).collect() };
    let along_x = [vec![0.0; 10], ramp(1.8)].concat();
    let logits = Tensor::<4>::from_data(TensorData::new(along_x, [1, 2, 1, 10]), &device);
    let map = labels_from_logits(logits, 20, 3);
    for v in 0..3 {
        let row: Vec<u8> = (0..20).map(|u| map.get(u, v)).collect();
        assert_eq!(row, [vec![0; 5], vec![1; 15]].concat(), "row {v}");
    }
    // Along the rows, class 1 scoring -(y - 0.3)(y - 9.1): rows 0 and 1 read it at 0 (clamped
    // from -0.25) and 0.25, below 0; the last row reads row 9 (clamped from 9.25, where the
    // extrapolated score would be below 0).
    let bump: Vec<f32> = (0..10)
        .map(|y| -(y as f32 - 0.3) * (y as f32 - 9.1))
        .collect();
    let along_y = [vec![0.0; 10], bump].concat();
    let logits = Tensor::<4>::from_data(TensorData::new(along_y, [1, 2, 10, 1]), &device);
    let map = labels_from_logits(logits, 1, 20);
    let column: Vec<u8> = (0..20).map(|v| map.get(0, v)).collect();
    assert_eq!(column, [vec![0; 2], vec![1; 18]].concat());
    // The same size is the plain argmax.
    let logits = Tensor::<4>::from_data(TensorData::new(ramp(1.8), [1, 1, 1, 10]), &device);
    assert_eq!(labels_from_logits(logits, 10, 1).labels, vec![0; 10]);
}

#[test]
fn same_seed_same_network_and_labels() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let config = SegNetConfig::new(3).with_width(4);
    let input = random_tensor([1, 3, 32, 64], 9, &device);
    let a = values(seeded_net(&config, 11, &device).forward(input.clone()));
    let b = values(seeded_net(&config, 11, &device).forward(input.clone()));
    let c = values(seeded_net(&config, 12, &device).forward(input));
    assert_eq!(a, b);
    assert_ne!(a, c, "the seed should change the initial weights");

    let net = seeded_net(&config, 11, &device);
    let rgb = random_image(40, 33, 10);
    assert_eq!(
        segment(&net, 1.0, &rgb, &device),
        segment(&net, 1.0, &rgb, &device)
    );
}

#[test]
fn label_map_masks_and_classes() {
    let _rng = pam_infer::device_rng::lock();
    #[rustfmt::skip]
    let labels = vec![
        0, 2, 2, 0,
        0, 2, 5, 0,
        1, 0, 0, 0,
    ];
    let map = LabelMap::new(4, 3, labels).unwrap();
    assert_eq!(map.get(2, 1), 5);
    let mask = map.mask_of(2);
    assert_eq!(mask.dimensions(), (4, 3));
    assert_eq!(
        mask.as_raw(),
        &vec![0, 255, 255, 0, 0, 255, 0, 0, 0, 0, 0, 0]
    );
    assert_eq!(map.mask_of(7).as_raw(), &vec![0; 12]);
    assert_eq!(map.count(0), 7);
    assert_eq!(map.classes_present(0), vec![1, 2, 5]);
    assert_eq!(map.classes_present(1), vec![1, 2, 5]);
    assert_eq!(map.classes_present(2), vec![2]);
    assert_eq!(map.classes_present(4), Vec::<u8>::new());

    let err = LabelMap::new(4, 3, vec![0; 11]).unwrap_err();
    assert!(
        err.to_string().contains("4x3") && err.to_string().contains("12"),
        "{err}"
    );
}

#[test]
fn an_empty_frame_gives_an_empty_map() {
    let _rng = pam_infer::device_rng::lock();
    let device = Device::default();
    let net = seeded_net(&SegNetConfig::new(2).with_width(4), 14, &device);
    let map = segment(&net, 1.0, &RgbImage::new(0, 0), &device);
    assert_eq!((map.width, map.height, map.labels.len()), (0, 0, 0));
}
