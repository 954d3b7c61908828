//! The pipeline's input side against independent computations: candidate pixels listed by
//! hand, scenes' own back-projection, and a real LineMod frame whose sampled points must lie
//! on the ground-truth-posed model.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{GrayImage, Luma, RgbImage};
use pam_infer::pipeline::{
    NotEstimated, ObjectHint, PixelBox, RgbdFrame, densefusion_crop, normalised_crop, sample_points,
};
use scenes::bop::{self, BopDataset, CameraEntry, DatasetCamera, GtEntry};
use scenes::{Intrinsics, LoadOptions, Mesh, Pose};

use crate::common;

const W: u32 = 64;
const H: u32 = 48;

fn camera() -> Intrinsics {
    Intrinsics {
        fx: 600.0,
        fy: 610.0,
        cx: 31.7,
        cy: 22.3,
        width: W,
        height: H,
    }
}

/// A 64x48 frame with depth `800 + u + 2 v` mm, holes (0) where `(u + v) % 7 == 0` and NaN
/// where `(u * v) % 11 == 5`, and a disc mask of radius 12 around (30, 20).
fn synthetic() -> (RgbdFrame, GrayImage) {
    let mut depth = Vec::new();
    let mut mask = GrayImage::new(W, H);
    for v in 0..H {
        for u in 0..W {
            let d = if (u + v) % 7 == 0 {
                0.0
            } else if (u * v) % 11 == 5 {
                f32::NAN
            } else {
                800.0 + u as f32 + 2.0 * v as f32
            };
            depth.push(d);
            let (du, dv) = (u as i32 - 30, v as i32 - 20);
            if du * du + dv * dv <= 144 {
                mask.put_pixel(u, v, Luma([255]));
            }
        }
    }
    let frame = RgbdFrame::new(RgbImage::new(W, H), depth, camera()).unwrap();
    (frame, mask)
}

/// The candidates listed directly from the definition: crop pixels in the mask whose depth
/// is finite and positive, row-major, as (crop index, u, v, depth mm).
fn candidates(frame: &RgbdFrame, mask: &GrayImage, crop: PixelBox) -> Vec<(u32, u32, u32, f32)> {
    let mut out = Vec::new();
    for v in crop.rmin..crop.rmax {
        for u in crop.cmin..crop.cmax {
            let d = frame.depth_mm()[(v * W + u) as usize];
            if mask.get_pixel(u, v)[0] != 0 && d.is_finite() && d > 0.0 {
                out.push(((v - crop.rmin) * crop.width() + (u - crop.cmin), u, v, d));
            }
        }
    }
    out
}

#[test]
fn subset_is_ascending_seeded_and_excludes_invalid_depth() {
    let (frame, mask) = synthetic();
    let crop = densefusion_crop(PixelBox::of_mask(&mask).unwrap(), W, H);
    // Tight box rows 8..33, columns 18..43 (25 x 25) -> 40 x 40, centre (20, 30), rows 0..40
    // and columns 10..50.
    assert_eq!(crop, PixelBox::new(0, 40, 10, 50));
    let expected = candidates(&frame, &mask, crop);
    assert!(expected.len() > 300, "{}", expected.len());
    let hint = ObjectHint::Mask(mask.clone());
    let a = sample_points(&frame, &hint, crop, 100, 7).unwrap();
    assert_eq!(a.choose.len(), 100);
    assert_eq!(a.points_m.len(), 100);
    assert_eq!(a.num_candidates, expected.len());
    assert!(a.choose.windows(2).all(|p| p[0] < p[1]), "not ascending");
    let allowed: Vec<u32> = expected.iter().map(|c| c.0).collect();
    assert!(a.choose.iter().all(|c| allowed.binary_search(c).is_ok()));
    assert_eq!(sample_points(&frame, &hint, crop, 100, 7).unwrap(), a);
    let b = sample_points(&frame, &hint, crop, 100, 8).unwrap();
    assert_ne!(a.choose, b.choose);
}

#[test]
fn few_candidates_wrap_from_the_start() {
    let (frame, mask) = synthetic();
    let crop = densefusion_crop(PixelBox::of_mask(&mask).unwrap(), W, H);
    let expected = candidates(&frame, &mask, crop);
    let n = 1000;
    let s = sample_points(&frame, &ObjectHint::Mask(mask), crop, n, 3).unwrap();
    assert!(expected.len() < n);
    let want: Vec<u32> = (0..n).map(|i| expected[i % expected.len()].0).collect();
    assert_eq!(s.choose, want);
}

#[test]
fn points_are_scenes_back_projection_in_metres() {
    let (frame, mask) = synthetic();
    let crop = densefusion_crop(PixelBox::of_mask(&mask).unwrap(), W, H);
    let expected = candidates(&frame, &mask, crop);
    let s = sample_points(&frame, &ObjectHint::Mask(mask), crop, 1000, 0).unwrap();
    for (i, p) in s.points_m.iter().enumerate() {
        let (_, u, v, d) = expected[i % expected.len()];
        let q = camera().back_project(f64::from(u), f64::from(v), f64::from(d)) / 1000.0;
        for (a, b) in p.iter().zip(q.to_array()) {
            assert!((f64::from(*a) - b).abs() < 1e-6, "point {i}: {p:?} vs {q}");
        }
        // Depth is 800 + u + 2v mm, so z identifies the pixel: u = column, v = row.
        let z = (800.0 + f64::from(u) + 2.0 * f64::from(v)) / 1000.0;
        assert!((f64::from(p[2]) - z).abs() < 1e-6);
    }
}

#[test]
fn subsets_are_uniform() {
    // 10 candidates, 3 drawn, 3000 seeds: each is drawn 900 times in expectation
    // (sd sqrt(3000 * 0.3 * 0.7) = 25).
    let depth: Vec<f32> = (0..10).map(|_| 500.0).collect();
    let k = Intrinsics {
        width: 10,
        height: 1,
        ..camera()
    };
    let frame = RgbdFrame::new(RgbImage::new(10, 1), depth, k).unwrap();
    let all = PixelBox::new(0, 1, 0, 10);
    let mut counts = [0u32; 10];
    for seed in 0..3000 {
        for c in sample_points(&frame, &ObjectHint::Box(all), all, 3, seed)
            .unwrap()
            .choose
        {
            counts[c as usize] += 1;
        }
    }
    assert!(
        counts.iter().all(|&c| (800..1000).contains(&c)),
        "{counts:?}"
    );
}

#[test]
fn a_box_hint_takes_valid_depth_inside_the_box_only() {
    let (frame, _) = synthetic();
    let tight = PixelBox::new(10, 14, 20, 26);
    let crop = densefusion_crop(tight, W, H);
    let mut inside = GrayImage::new(W, H);
    for v in 10..14 {
        for u in 20..26 {
            inside.put_pixel(u, v, Luma([1]));
        }
    }
    let expected = candidates(&frame, &inside, crop);
    let s = sample_points(&frame, &ObjectHint::Box(tight), crop, 24, 0).unwrap();
    assert_eq!(s.num_candidates, expected.len());
    assert!(expected.len() < 24, "{}", expected.len());
    assert_eq!(s.choose[0], expected[0].0);
}

#[test]
fn nan_or_missing_depth_is_not_estimated() {
    let k = Intrinsics {
        width: 4,
        height: 2,
        ..camera()
    };
    let depth = vec![
        f32::NAN,
        0.0,
        f32::NAN,
        -3.0,
        f32::INFINITY,
        f32::NAN,
        0.0,
        0.0,
    ];
    let frame = RgbdFrame::new(RgbImage::new(4, 2), depth, k).unwrap();
    let all = PixelBox::new(0, 2, 0, 4);
    let err = sample_points(&frame, &ObjectHint::Box(all), all, 500, 0).unwrap_err();
    assert_eq!(err, NotEstimated::NoValidDepth { object_pixels: 8 });
    assert!(err.to_string().contains("8 pixels"), "{err}");
    // A box hint away from the crop selects nothing.
    let away = ObjectHint::Box(PixelBox::new(0, 2, 3, 4));
    let left = PixelBox::new(0, 2, 0, 2);
    assert_eq!(
        sample_points(&frame, &away, left, 5, 0),
        Err(NotEstimated::EmptyMask)
    );
}

#[test]
fn normalised_crop_of_a_frame() {
    let mut rgb = RgbImage::new(W, H);
    rgb.put_pixel(12, 5, image::Rgb([200, 100, 50]));
    let crop = PixelBox::new(0, 40, 10, 50);
    let x = normalised_crop(&rgb, crop).unwrap();
    assert_eq!(x.len(), 3 * 40 * 40);
    let at = 5 * 40 + 2; // row 5, column 12 - 10
    // (200 - 0.485) / 0.229 = 871.245; (100 - 0.456) / 0.224 = 444.393; (50 - 0.406) / 0.225
    // = 220.418.
    for (c, want) in [(0, 871.2445415), (1, 444.3928571), (2, 220.4177778)] {
        let got = f64::from(x[c * 1600 + at]);
        assert!((got - want).abs() < 1e-3, "channel {c}: {got} vs {want}");
    }
}

/// The numbers after `key:` on a line of DenseFusion's `gt.yml`.
fn yml_numbers(text: &str, key: &str) -> Vec<f64> {
    let line = text
        .lines()
        .find(|l| l.contains(&format!("{key}:")))
        .unwrap_or_else(|| panic!("gt.yml has no {key}"));
    let list = line.split('[').nth(1).unwrap().split(']').next().unwrap();
    list.split(',').map(|v| v.trim().parse().unwrap()).collect()
}

/// Lays DenseFusion's LineMod frame 0 of object 01 out as a one-image BOP dataset (scene 1,
/// image 0) and returns its root, the gt pose and `obj_bb`.
fn linemod_as_bop(src: &Path, root: &Path) -> (Pose, [i32; 4]) {
    let gt = std::fs::read_to_string(src.join("gt.yml")).unwrap();
    let r: [f64; 9] = yml_numbers(&gt, "cam_R_m2c").try_into().unwrap();
    let t: [f64; 3] = yml_numbers(&gt, "cam_t_m2c").try_into().unwrap();
    let bb: Vec<i32> = yml_numbers(&gt, "obj_bb")
        .iter()
        .map(|&v| v as i32)
        .collect();
    let pose = Pose::from_row_major(r, t);
    let k = Intrinsics::LINEMOD;
    let write = |p: PathBuf, s: String| scenes::io::write_atomic(&p, s.as_bytes()).unwrap();
    write(
        root.join("camera.json"),
        DatasetCamera::from_intrinsics(&k, 1.0).to_json().unwrap(),
    );
    let scene = root.join("test/000001");
    for (from, to) in [
        ("rgb/0000.png", "rgb/000000.png"),
        ("depth/0000.png", "depth/000000.png"),
    ] {
        std::fs::create_dir_all(scene.join(to).parent().unwrap()).unwrap();
        std::fs::copy(src.join(from), scene.join(to)).unwrap();
    }
    // DenseFusion's masks are 3-channel 0/255; it tests channel 0 == 255.
    let mask3 = image::open(src.join("mask/0000.png")).unwrap().to_rgb8();
    let mask = GrayImage::from_fn(mask3.width(), mask3.height(), |u, v| {
        Luma([if mask3.get_pixel(u, v)[0] == 255 {
            255
        } else {
            0
        }])
    });
    bop::images::write_mask(&scene.join("mask_visib/000000_000000.png"), &mask).unwrap();
    let cams = BTreeMap::from([(0, CameraEntry::new(&k, 1.0))]);
    write(
        scene.join("scene_camera.json"),
        bop::scene_camera_to_json(&cams).unwrap(),
    );
    let gts = BTreeMap::from([(0, vec![GtEntry { obj_id: 1, pose }])]);
    write(
        scene.join("scene_gt.json"),
        bop::scene_gt_to_json(&gts).unwrap(),
    );
    (pose, [bb[0], bb[1], bb[2], bb[3]])
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Distance (mm) from each point to the nearest of `vertices`. Plain arrays: infer and scenes
/// may resolve different glam versions.
fn nearest(points_mm: &[[f64; 3]], vertices: &[[f64; 3]]) -> Vec<f64> {
    let d2 = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>();
    points_mm
        .iter()
        .map(|p| {
            vertices
                .iter()
                .map(|q| d2(p, q))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .collect()
}

#[test]
fn real_linemod_points_lie_on_the_posed_model() {
    let (Some(src), Some(models)) = (
        common::shared("real/Linemod_preprocessed/data/01"),
        common::shared("meshes/lm/models"),
    ) else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let (pose, obj_bb) = linemod_as_bop(&src, tmp.path());
    let scene = BopDataset::open(tmp.path())
        .unwrap()
        .split("test")
        .unwrap()
        .scene(1)
        .unwrap();
    let frame = RgbdFrame::load_bop(&scene, 0).unwrap();
    assert_eq!(*frame.intrinsics(), Intrinsics::LINEMOD);
    let mask = scene.load_mask_visib(0, 0).unwrap();

    // DenseFusion's LineMod test path: the crop from obj_bb, the points from the mask.
    let crop = densefusion_crop(PixelBox::from_bop_bbox(obj_bb, 640, 480).unwrap(), 640, 480);
    assert_eq!(crop, PixelBox::new(139, 219, 226, 306));
    let s = sample_points(&frame, &ObjectHint::Mask(mask), crop, 500, 1).unwrap();
    assert!(s.num_candidates > 1000, "{}", s.num_candidates);

    let opts = LoadOptions {
        skip_textures: true,
        ..Default::default()
    };
    let mesh = Mesh::load(&models.join("obj_000001.ply"), &opts).unwrap();
    let posed: Vec<[f64; 3]> = mesh
        .positions
        .iter()
        .map(|p| pose.transform_point(p.as_dvec3()).to_array())
        .collect();
    let points_mm: Vec<[f64; 3]> = s
        .points_m
        .iter()
        .map(|p| p.map(|c| f64::from(c) * 1000.0))
        .collect();
    let on_model = median(nearest(&points_mm, &posed));
    // shared/real/SOURCES.md measured this frame's sensor depth at a median 9.2 mm behind the
    // ground-truth model surface; moved back along their rays by that much, the points should
    // lie on the model to about the vertex spacing.
    let unbiased: Vec<[f64; 3]> = points_mm
        .iter()
        .map(|p| p.map(|c| c * (p[2] - 9.2) / p[2]))
        .collect();
    let on_model_unbiased = median(nearest(&unbiased, &posed));

    // Control: the same pixels with rows and columns swapped must land far off the model,
    // so the check above can tell a wrong pixel convention.
    let k = frame.intrinsics();
    let swapped: Vec<[f64; 3]> = (0..s.choose.len())
        .map(|i| {
            let (u, v) = s.pixel(i);
            k.back_project(f64::from(v), f64::from(u), points_mm[i][2])
                .to_array()
        })
        .collect();
    let off_model = median(nearest(&swapped, &posed));
    eprintln!(
        "median distance to the model: {on_model:.2} mm, {on_model_unbiased:.2} mm without the \
         sensor's depth offset (swapped axes: {off_model:.1} mm)"
    );
    assert!(on_model < 8.0, "{on_model} mm");
    assert!(on_model_unbiased < 2.5, "{on_model_unbiased} mm");
    assert!(off_model > 50.0, "{off_model} mm");
}
