//! YCB-Video's native layout against the shared frames: values read independently (scipy's
//! `loadmat` and PIL, once, by hand) and the poses checked against the pixels.

use std::path::PathBuf;

use glam::DVec3;
use scenes::AnnotatedFrame;
use scenes::real::YcbVideo;

use super::support::{
    count, depth_residuals, fraction_in_mask, median, median_abs, transposed, union, wrong_units,
};
use crate::common;

pub fn root() -> Option<PathBuf> {
    common::shared("real/YCB_Video_Dataset")
}

/// What scipy / PIL read from one frame's files.
struct Expected {
    id: &'static str,
    cls: &'static [u32],
    /// `(label.png == cls).sum()` per class, in `cls` order.
    label_pixels: &'static [usize],
    /// `depth.png[200, 300]` (row, column) in raw units; mm = raw / 10000 * 1000.
    depth_raw_at_300_200: u16,
    /// `color.png[240, 320]`, RGB (the synthetic frame's alpha dropped).
    rgb_at_320_240: [u8; 3],
    /// `poses[0, :3, 0]` (first row of R) and `poses[:, 3, 0]` (t, metres) of the first object.
    r0_row0: [f64; 3],
    t0_m: [f64; 3],
}

const EXPECTED: [Expected; 3] = [
    Expected {
        id: "data/0000/000001",
        cls: &[8, 14, 21],
        label_pixels: &[18265, 20100, 22265],
        depth_raw_at_300_200: 5500,
        rgb_at_320_240: [72, 57, 50],
        r0_row0: [
            0.023388461238133155,
            -0.6309259097300829,
            0.7754917946168369,
        ],
        t0_m: [
            -0.030632231140806272,
            -0.00803169956929697,
            0.5926409962060182,
        ],
    },
    Expected {
        id: "data/0000/000002",
        cls: &[8, 14, 21],
        label_pixels: &[18256, 20121, 22272],
        depth_raw_at_300_200: 5500,
        rgb_at_320_240: [62, 29, 4],
        r0_row0: [0.023728689408390954, -0.630560703036521, 0.7757781615453593],
        t0_m: [
            -0.030958847310268475,
            -0.0077727835367356396,
            0.5924974912924775,
        ],
    },
    Expected {
        id: "data_syn/000000",
        cls: &[20, 6, 2, 16, 8, 4],
        label_pixels: &[16113, 14685, 39698, 20212, 4028, 45],
        depth_raw_at_300_200: 8253,
        rgb_at_320_240: [0, 0, 0],
        // float32 in the file: these are its values widened to f64.
        r0_row0: [0.7863332629203796, 0.617200493812561, -0.027268359437584877],
        t0_m: [
            -0.12028899788856506,
            -0.05203099921345711,
            0.8477339744567871,
        ],
    },
];

#[test]
fn every_frame_reads_as_the_files_say() {
    let Some(root) = root() else { return };
    let ds = YcbVideo::open(&root).unwrap();
    assert_eq!(ds.classes().len(), 21);
    assert_eq!(ds.class_name(14), Some("025_mug"));
    assert_eq!(ds.class_id("061_foam_brick"), Some(21));
    let mut ids = ds.ids_in("data/0000").unwrap();
    ids.extend(ds.ids_in("data_syn").unwrap());
    assert_eq!(
        ids,
        EXPECTED
            .iter()
            .map(|e| e.id.to_string())
            .collect::<Vec<_>>()
    );
    for e in &EXPECTED {
        let f = ds.frame(e.id).unwrap();
        assert_eq!(f.rgb.dimensions(), (640, 480), "{}", e.id);
        let k = f.intrinsics;
        assert_eq!(
            (k.fx, k.fy, k.cx, k.cy, k.width, k.height),
            (1066.778, 1067.487, 312.9869, 241.3109, 640, 480),
            "{}",
            e.id
        );
        assert_eq!(
            f.objects.iter().map(|o| o.obj_id).collect::<Vec<_>>(),
            e.cls,
            "{}",
            e.id
        );
        let px: Vec<usize> = f.objects.iter().map(|o| count(&o.mask_visib)).collect();
        assert_eq!(px, e.label_pixels, "{}", e.id);
        let d = f.depth_mm.get_pixel(300, 200).0[0];
        assert_eq!(d, f32::from(e.depth_raw_at_300_200) / 10.0, "{}", e.id);
        assert_eq!(f.rgb.get_pixel(320, 240).0, e.rgb_at_320_240, "{}", e.id);
        let p = f.objects[0].pose;
        // Row 0 of R is (R e_x).x, (R e_y).x, (R e_z).x.
        let row0 = [p.r.col(0).x, p.r.col(1).x, p.r.col(2).x];
        for (a, b) in row0.iter().zip(e.r0_row0) {
            assert!((a - b).abs() < 1e-15, "{}: R row 0 {row0:?}", e.id);
        }
        let t_mm = DVec3::from_array(e.t0_m) * 1000.0;
        assert!((p.t_mm - t_mm).length() < 1e-9, "{}: t {}", e.id, p.t_mm);
        // The files' rotations are orthonormal to about 1e-6 (scipy: max |RᵀR - I| 1.2e-6).
        assert!(p.orthonormality_error() < 1e-5, "{}", e.id);
    }
}

#[test]
fn real_frames_have_box_txt_boxes_and_synthetic_ones_none() {
    let Some(root) = root() else { return };
    let ds = YcbVideo::open(&root).unwrap();
    let f = ds.frame("data/0000/000001").unwrap();
    // box.txt: "009_gelatin_box 185.27 131.89 324.51 322.94": floor / ceil of the corners.
    assert_eq!(f.objects[0].bbox_xywh, Some([185, 131, 140, 192]));
    // "061_foam_brick 378.89 214.97 539.54 404.11"
    assert_eq!(f.objects[2].bbox_xywh, Some([378, 214, 162, 191]));
    let s = ds.frame("data_syn/000000").unwrap();
    assert!(s.objects.iter().all(|o| o.bbox_xywh.is_none()));
}

#[test]
fn points_xyz_reads_in_millimetres() {
    let Some(root) = root() else { return };
    let ds = YcbVideo::open(&root).unwrap();
    // numpy.loadtxt: 2621 points, first (-0.018765, -0.048309, 0.001754) m.
    let p = ds.points_xyz("009_gelatin_box").unwrap();
    assert_eq!(p.len(), 2621);
    assert!((p[0] - DVec3::new(-18.765, -48.309, 1.754)).length() < 1e-9);
    let mug = ds.points_xyz_of(14).unwrap();
    assert!((mug[2620] - DVec3::new(-35.4, -32.176, 41.44)).length() < 1e-9);
}

/// Projection and depth metrics of one object for a pose (see `support`).
pub struct Fit {
    pub in_own_mask: f64,
    pub in_any_mask: f64,
    pub depth_median_abs_mm: f64,
    pub depth_median_mm: f64,
}

pub fn fit(frame: &AnnotatedFrame, i: usize, points: &[DVec3], pose: &scenes::Pose) -> Fit {
    let o = &frame.objects[i];
    let all: Vec<_> = frame.objects.iter().map(|o| &o.mask_visib).collect();
    let any = union(&all);
    let k = &frame.intrinsics;
    let res = depth_residuals(points, pose, k, &o.mask_visib, &frame.depth_mm, 2);
    Fit {
        in_own_mask: fraction_in_mask(points, pose, k, &o.mask_visib),
        in_any_mask: fraction_in_mask(points, pose, k, &any),
        depth_median_abs_mm: median_abs(&res),
        depth_median_mm: median(&res),
    }
}

#[test]
fn poses_agree_with_masks_and_depth() {
    let Some(root) = root() else { return };
    let ds = YcbVideo::open(&root).unwrap();
    let mut rejected = 0;
    for id in ["data/0000/000001", "data/0000/000002"] {
        let f = ds.frame(id).unwrap();
        for (i, o) in f.objects.iter().enumerate() {
            let pts = ds.points_xyz_of(o.obj_id).unwrap();
            let good = fit(&f, i, &pts, &o.pose);
            let tr = fit(&f, i, &pts, &transposed(&o.pose));
            let metres = fit(&f, i, &pts, &wrong_units(&o.pose, 1e-3));
            println!(
                "{id} cls {:2}: in own mask {:.3}, in any {:.3}, depth median {:+.2} mm, \
                 |median| {:.2} mm; R transposed ({:.0} deg away): {:.3} / {:.1} mm; t in \
                 metres: {:.3}",
                o.obj_id,
                good.in_own_mask,
                good.in_any_mask,
                good.depth_median_mm,
                good.depth_median_abs_mm,
                o.pose.distance_to(&transposed(&o.pose)).0.to_degrees(),
                tr.in_own_mask,
                tr.depth_median_abs_mm,
                metres.in_any_mask,
            );
            // SOURCES.md: 0.98-0.99 of the points on the label, the mug (14) partly hidden
            // by the foam brick (0.74 on its own label, 0.99 on any label).
            let own = if o.obj_id == 14 { 0.7 } else { 0.95 };
            assert!(good.in_own_mask > own, "{id} cls {}", o.obj_id);
            assert!(good.in_any_mask > 0.95, "{id} cls {}", o.obj_id);
            // Sensor noise and the sparse points: SOURCES.md found |Δ| medians of 1.5-3 mm.
            assert!(good.depth_median_abs_mm < 5.0, "{id} cls {}", o.obj_id);
            // The same checks reject metres read as mm, and a transposed rotation wherever
            // Rᵀ is a different pose: a half turn is its own transpose (the foam brick's
            // rotation is close to one), so there the check cannot tell and is skipped.
            assert!(metres.in_any_mask < 0.5, "{id} cls {}", o.obj_id);
            let (r_to_rt, _) = o.pose.distance_to(&transposed(&o.pose));
            let tr_passes = tr.in_own_mask > own && tr.depth_median_abs_mm < 5.0;
            if r_to_rt.to_degrees() > 20.0 {
                assert!(!tr_passes, "{id} cls {}: R transposed still fits", o.obj_id);
                rejected += 1;
            }
        }
    }
    assert!(
        rejected >= 4,
        "the transposed rotation was tested on {rejected} objects"
    );
}

#[test]
fn synthetic_frame_poses_agree_with_masks() {
    let Some(root) = root() else { return };
    let ds = YcbVideo::open(&root).unwrap();
    let f = ds.frame("data_syn/000000").unwrap();
    let mut over = 0;
    for (i, o) in f.objects.iter().enumerate() {
        let pts = ds.points_xyz_of(o.obj_id).unwrap();
        let good = fit(&f, i, &pts, &o.pose);
        println!(
            "data_syn cls {:2}: in any mask {:.3}, |depth| median {:.2} mm",
            o.obj_id, good.in_any_mask, good.depth_median_abs_mm
        );
        // SOURCES.md: 0.74-0.99 on some object's label (heavy occlusion, one object half
        // outside the image); the renderer's depth is exact up to the points' sparsity.
        assert!(good.in_any_mask > 0.7, "cls {}", o.obj_id);
        if good.in_any_mask > 0.9 {
            over += 1;
        }
    }
    assert!(over >= 4, "{over} of 6 objects mostly on labels");
}
