//! One sample from a hand-built frame: the cloud, the choice of pixels, the crop, the target,
//! the noise and the normalisation against values computed here; the skips; the tensors.

use burn::prelude::*;
use image::Luma;
use pam_infer::pipeline::PixelBox;
use pam_train::data::{Augmentation, CropRule, SampleOptions, Skip, sample};
use scenes::glam::DVec3;

use crate::fixtures::{self, K, ONE, SIDE_MM, cube_frame, table};

fn plain(num_points: usize) -> SampleOptions {
    SampleOptions {
        crop_scale: 1.0,
        num_points,
        num_model_points: 300,
        crop: CropRule::Mask,
        min_valid_depth_px: 50,
        augment: Augmentation::off(),
    }
}

/// The frame of [`ONE`], with the depth of every 7th mask pixel (in raster order) removed.
fn holed_frame() -> (scenes::AnnotatedFrame, usize) {
    let mut f = cube_frame("one", &[ONE]);
    let mut k = 0;
    let mut valid = 0;
    for v in 0..K.height {
        for u in 0..K.width {
            if f.objects[0].mask_visib.get_pixel(u, v)[0] == 0 {
                continue;
            }
            if k % 7 == 0 {
                f.depth_mm.put_pixel(u, v, Luma([0.0]));
            } else {
                valid += 1;
            }
            k += 1;
        }
    }
    (f, valid)
}

fn close(a: f32, b: f64, tol: f64) -> bool {
    (f64::from(a) - b).abs() <= tol
}

#[test]
fn points_are_the_back_projected_mask_pixels_with_depth() {
    let (frame, valid) = holed_frame();
    let s = sample(&frame, 0, &table(), &plain(200), 3).unwrap();
    assert!(valid > 200, "{valid} valid pixels");
    assert_eq!(s.choose.len(), 200);
    assert_eq!(s.points_m.len(), 200);
    // Subsampled: strictly ascending indices, each a mask pixel with depth.
    assert!(s.choose.windows(2).all(|w| w[0] < w[1]));
    let crop_w = s.crop.width();
    for (i, &c) in s.choose.iter().enumerate() {
        let (u, v) = (s.crop.cmin + c % crop_w, s.crop.rmin + c / crop_w);
        assert_eq!(
            frame.objects[0].mask_visib.get_pixel(u, v)[0],
            255,
            "({u}, {v})"
        );
        let z_mm = f64::from(frame.depth_mm.get_pixel(u, v)[0]);
        assert!(z_mm > 0.0, "pixel ({u}, {v}) has no depth");
        // The face is at 500 - 30 = 470 mm.
        assert!((z_mm - 470.0).abs() < 1e-3);
        let z = z_mm / 1000.0;
        let expected = [
            (f64::from(u) - 80.0) * z / 200.0,
            (f64::from(v) - 60.0) * z / 200.0,
            z,
        ];
        for (got, want) in s.points_m[i].iter().zip(expected) {
            assert!(close(*got, want, 1e-6), "point {i}");
        }
    }
}

#[test]
fn fewer_candidates_than_points_wrap_around() {
    let (frame, valid) = holed_frame();
    let n = valid + 37;
    let s = sample(&frame, 0, &table(), &plain(n), 3).unwrap();
    // All candidates once in raster order, then again from the start.
    assert!(s.choose[..valid].windows(2).all(|w| w[0] < w[1]));
    for i in valid..n {
        assert_eq!(s.choose[i], s.choose[i - valid]);
        assert_eq!(s.points_m[i], s.points_m[i - valid]);
    }
}

#[test]
fn the_crop_is_the_border_list_box_of_the_mask() {
    let frame = cube_frame("one", &[ONE]);
    let s = sample(&frame, 0, &table(), &plain(100), 3).unwrap();
    // The mask spans rows 39..74 and columns 72..106 (35 x 34 pixels); both sides grow to
    // 40 around the centres int(113 / 2) = 56 and int(178 / 2) = 89.
    assert_eq!(
        PixelBox::of_mask(&frame.objects[0].mask_visib),
        Some(PixelBox::new(39, 74, 72, 106))
    );
    assert_eq!(s.crop, PixelBox::new(36, 76, 69, 109));
    assert_eq!(s.image_hw, [40, 40]);
    assert_eq!(s.image.len(), 3 * 40 * 40);

    // LineMod's rule: the dataset's box [x 10, y 20, w 50, h 30]: rows 20..50 grow to 40
    // around 35 (15..55), columns 10..60 to 80 around 35 (-5..75, shifted to 0..80).
    let mut boxed = frame.clone();
    boxed.objects[0].bbox_xywh = Some([10, 20, 50, 30]);
    let options = SampleOptions {
        crop: CropRule::DatasetBox,
        ..plain(20)
    };
    let s = sample(&boxed, 0, &table(), &options, 3).unwrap();
    assert_eq!(s.crop, PixelBox::new(15, 55, 0, 80));
    assert_eq!(s.image_hw, [40, 80]);
    // The mask rule ignores the dataset's box.
    let s = sample(&boxed, 0, &table(), &plain(20), 3).unwrap();
    assert_eq!(s.crop, PixelBox::new(36, 76, 69, 109));
}

#[test]
fn normalisation_of_known_pixels() {
    let frame = cube_frame("one", &[ONE]);
    let s = sample(&frame, 0, &table(), &plain(100), 3).unwrap();
    let plane = 40 * 40;
    // Crop pixel (0, 0) is frame pixel (69, 36), coloured (69, 72, 105):
    // (69 - 0.485) / 0.229, (72 - 0.456) / 0.224, (105 - 0.406) / 0.225.
    assert!(close(s.image[0], 299.192_139_7, 1e-3), "{}", s.image[0]);
    assert!(close(s.image[plane], 319.392_857_1, 1e-3));
    assert!(close(s.image[2 * plane], 464.862_222_2, 1e-3));
    // The whole crop is there, masked or not: crop (row 39, column 39) is frame (108, 75).
    let i = 39 * 40 + 39;
    let [r, g, b] = fixtures::colour(108, 75).map(f64::from);
    assert!(close(s.image[i], (r - 0.485) / 0.229, 1e-3));
    assert!(close(s.image[plane + i], (g - 0.456) / 0.224, 1e-3));
    assert!(close(s.image[2 * plane + i], (b - 0.406) / 0.225, 1e-3));
}

#[test]
fn target_is_the_posed_model_points_on_the_cube() {
    let frame = cube_frame("one", &[ONE]);
    let s = sample(&frame, 0, &table(), &plain(100), 3).unwrap();
    assert_eq!(s.model_points_m.len(), 300);
    assert_eq!((s.obj_id, s.class, s.symmetric), (1, 0, false));
    let r = ONE.rotation();
    let t = DVec3::from(ONE.t_mm) / 1000.0;
    let half_m = SIDE_MM / 2000.0;
    for (m, p) in s.model_points_m.iter().zip(&s.target_m) {
        let m = DVec3::from(m.map(f64::from));
        // On the cube's surface, in metres.
        assert!((m.abs().max_element() - half_m).abs() < 1e-6, "{m}");
        let expected = r * m + t;
        for a in 0..3 {
            assert!(close(p[a], expected[a], 1e-6));
        }
    }
    // A fresh subset per seed, from the same pool.
    let other = sample(&frame, 0, &table(), &plain(100), 4).unwrap();
    assert_ne!(other.model_points_m, s.model_points_m);
    let objects = table();
    let pool = &objects.get(1).unwrap().pool_m;
    assert!(other.model_points_m.iter().all(|p| pool.contains(p)));
}

#[test]
fn translation_noise_moves_points_and_target_alike() {
    let frame = cube_frame("one", &[ONE]);
    let clean = sample(&frame, 0, &table(), &plain(100), 9).unwrap();
    let mut options = plain(100);
    options.augment.translation_noise_m = 0.03;
    let noisy = sample(&frame, 0, &table(), &options, 9).unwrap();
    assert_eq!(noisy.choose, clean.choose);
    assert_eq!(noisy.image, clean.image);
    let d = noisy.translation_noise_m;
    assert!(d.iter().all(|c| c.abs() <= 0.03) && d.iter().any(|c| *c != 0.0));
    assert_eq!(clean.translation_noise_m, [0.0; 3]);
    let pairs = noisy
        .points_m
        .iter()
        .zip(&clean.points_m)
        .chain(noisy.target_m.iter().zip(&clean.target_m));
    for (a, b) in pairs {
        for k in 0..3 {
            assert!(((a[k] - b[k]) - d[k]).abs() < 1e-6);
        }
    }
    // Other seeds draw other offsets.
    let again = sample(&frame, 0, &table(), &options, 10).unwrap();
    assert_ne!(again.translation_noise_m, d);
}

#[test]
fn instances_that_cannot_give_a_sample_say_why() {
    let objects = table();
    let frame = cube_frame("one", &[ONE]);
    // Exactly 50 mask pixels with depth are not enough (DenseFusion asks for more than 50);
    // 51 are.
    let keep_valid = |n: usize| {
        let mut f = frame.clone();
        let mut k = 0;
        for v in 0..K.height {
            for u in 0..K.width {
                if f.objects[0].mask_visib.get_pixel(u, v)[0] != 0 {
                    if k >= n {
                        f.depth_mm.put_pixel(u, v, Luma([0.0]));
                    }
                    k += 1;
                }
            }
        }
        f
    };
    assert_eq!(
        sample(&keep_valid(50), 0, &objects, &plain(10), 1),
        Err(Skip::TooFewValidDepthPixels {
            found: 50,
            needed_more_than: 50
        })
    );
    let s = sample(&keep_valid(51), 0, &objects, &plain(10), 1).unwrap();
    assert!(s.choose.len() == 10);

    assert_eq!(
        sample(&frame, 1, &objects, &plain(10), 1),
        Err(Skip::NoSuchInstance {
            instance: 1,
            count: 1
        })
    );
    let mut other = frame.clone();
    other.objects[0].obj_id = 3;
    assert_eq!(
        sample(&other, 0, &objects, &plain(10), 1),
        Err(Skip::NotInTable { obj_id: 3 })
    );
    // BOP's box of an invisible instance.
    let mut boxed = frame.clone();
    boxed.objects[0].bbox_xywh = Some([-1, -1, -1, -1]);
    let options = SampleOptions {
        crop: CropRule::DatasetBox,
        ..plain(10)
    };
    assert_eq!(
        sample(&boxed, 0, &objects, &options, 1),
        Err(Skip::EmptyCrop)
    );
    // A dataset box far from the mask: no mask pixel in the crop.
    boxed.objects[0].bbox_xywh = Some([0, 0, 10, 10]);
    assert!(matches!(
        sample(&boxed, 0, &objects, &options, 1),
        Err(Skip::NoPoints(_))
    ));
    let mut bad = frame.clone();
    bad.objects[0].mask_visib = image::GrayImage::new(10, 10);
    assert!(matches!(
        sample(&bad, 0, &objects, &plain(10), 1),
        Err(Skip::BadFrame(m)) if m.contains("10x10")
    ));
}

#[test]
fn tensors_have_the_shapes_and_values_of_the_sample() {
    let frame = cube_frame("one", &[ONE]);
    let s = sample(&frame, 0, &table(), &plain(64), 3).unwrap();
    let device = Device::default();
    let t = s.tensors(&device);
    assert_eq!(t.image.dims(), [1, 3, 40, 40]);
    assert_eq!(t.points.dims(), [1, 64, 3]);
    assert_eq!(t.choose.dims(), [1, 64]);
    assert_eq!(t.model_points.dims(), [1, 300, 3]);
    assert_eq!(t.target.dims(), [1, 300, 3]);
    assert_eq!(t.class.dims(), [1]);
    let image: Vec<f32> = t.image.into_data().convert::<f32>().try_to_vec().unwrap();
    assert_eq!(image, s.image);
    let choose: Vec<i64> = t.choose.into_data().iter::<i64>().collect();
    assert_eq!(
        choose,
        s.choose.iter().map(|&c| i64::from(c)).collect::<Vec<_>>()
    );
    let target: Vec<f32> = t.target.into_data().convert::<f32>().try_to_vec().unwrap();
    assert_eq!(target[3..6], s.target_m[1]);
    let class: Vec<i64> = t.class.into_data().iter::<i64>().collect();
    assert_eq!(class, vec![0]);
}
