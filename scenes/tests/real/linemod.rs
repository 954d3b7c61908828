//! DenseFusion's `Linemod_preprocessed` layout against the shared ape frame: values read
//! independently (PIL / PyYAML, once, by hand), and the pose checked against the pixels with
//! the LineMod mesh.

use std::path::PathBuf;

use glam::DVec3;
use scenes::real::{LinemodPreprocessed, MaskSource};
use scenes::{Intrinsics, LoadOptions, Mesh};

use super::support::{
    count, depth_residuals, fraction_in_mask, median, median_abs, transposed, wrong_units,
};
use crate::common;

pub fn root() -> Option<PathBuf> {
    common::shared("real/Linemod_preprocessed")
}

#[test]
fn the_ape_frame_reads_as_the_files_say() {
    let Some(root) = root() else { return };
    let ds = LinemodPreprocessed::open(&root).unwrap();
    assert_eq!(ds.objects().unwrap(), vec![1]);
    let ape = ds.object(1).unwrap();
    assert!(ape.info().is_none());
    assert_eq!(ape.gt().len(), 1);
    let f = ape.frame(0, MaskSource::GroundTruth).unwrap();
    assert_eq!(f.rgb.dimensions(), (640, 480));
    // No info.yml here: the LineMod camera (DenseFusion's `datasets/linemod/dataset.py`).
    assert_eq!(f.intrinsics, Intrinsics::LINEMOD);
    assert_eq!(f.objects.len(), 1);
    let o = &f.objects[0];
    assert_eq!(o.obj_id, 1);
    // PIL: (mask == 255).all(axis=2).sum() = 1618; the box of gt.yml.
    assert_eq!(count(&o.mask_visib), 1618);
    assert_eq!(o.bbox_xywh, Some([244, 150, 44, 58]));
    // PIL: depth[180, 265] = 1016 (mm), rgb[180, 265] = (103, 35, 22).
    assert_eq!(f.depth_mm.get_pixel(265, 180).0[0], 1016.0);
    assert_eq!(f.rgb.get_pixel(265, 180).0, [103, 35, 22]);
    // gt.yml: cam_R_m2c row-major, cam_t_m2c mm.
    let p = o.pose;
    assert_eq!(p.r.col(1).x, 0.99404401); // row 0, column 1
    assert_eq!(p.r.col(0).y, 0.57332098); // row 1, column 0
    assert_eq!(p.r.col(2).z, -0.57120699);
    assert_eq!(
        p.t_mm,
        DVec3::new(-105.35775150, -117.52119142, 1014.87701320)
    );

    let s = ape.frame(0, MaskSource::SegNet).unwrap();
    // PIL: (label == 255).sum() = 1562; no ground-truth box with predicted masks.
    assert_eq!(count(&s.objects[0].mask_visib), 1562);
    assert_eq!(s.objects[0].bbox_xywh, None);
    assert_eq!(s.objects[0].pose, p);
}

#[test]
fn the_ape_pose_agrees_with_its_mask_and_depth() {
    let (Some(root), Some(meshes)) = (root(), common::shared("meshes/lm")) else {
        return;
    };
    let mesh = Mesh::load(
        &meshes.join("models/obj_000001.ply"),
        &LoadOptions::default(),
    )
    .unwrap();
    let pts: Vec<DVec3> = mesh.positions.iter().map(|p| p.as_dvec3()).collect();
    assert_eq!(pts.len(), 5841);
    let ds = LinemodPreprocessed::open(&root).unwrap();
    let f = ds
        .object(1)
        .unwrap()
        .frame(0, MaskSource::GroundTruth)
        .unwrap();
    let o = &f.objects[0];
    let k = &f.intrinsics;
    let in_mask = fraction_in_mask(&pts, &o.pose, k, &o.mask_visib);
    let res = depth_residuals(&pts, &o.pose, k, &o.mask_visib, &f.depth_mm, 1);
    let within_20 = res.iter().filter(|d| d.abs() < 20.0).count() as f64 / res.len() as f64;
    println!(
        "ape: {in_mask:.3} of the vertices in the mask; depth median {:+.2} mm, |median| {:.2} mm \
         over {} px, {within_20:.3} within 20 mm",
        median(&res),
        median_abs(&res),
        res.len()
    );
    // SOURCES.md: 0.939 in the mask (edge pixels), and the sensor depth lies about 9 mm
    // behind the model surface in this frame (+9.2 mm median).
    assert!(in_mask > 0.9);
    assert!(median_abs(&res) < 15.0);
    assert!(within_20 > 0.8);
    assert!(res.len() > 1500);

    let tr = transposed(&o.pose);
    let tr_in = fraction_in_mask(&pts, &tr, k, &o.mask_visib);
    let tr_res = depth_residuals(&pts, &tr, k, &o.mask_visib, &f.depth_mm, 1);
    println!(
        "ape, R transposed: {tr_in:.3} in the mask, |median| {:.2} mm",
        median_abs(&tr_res)
    );
    assert!(!(tr_in > 0.9 && median_abs(&tr_res) < 15.0));
    let metres = wrong_units(&o.pose, 1e-3);
    assert!(fraction_in_mask(&pts, &metres, k, &o.mask_visib) < 0.5);

    // SegNet's mask is a prediction: most vertices still fall on it.
    let s = ds.object(1).unwrap().frame(0, MaskSource::SegNet).unwrap();
    let seg = fraction_in_mask(&pts, &s.objects[0].pose, k, &s.objects[0].mask_visib);
    println!("ape: {seg:.3} of the vertices in the SegNet mask");
    assert!(seg > 0.8);
}

#[test]
fn info_yml_and_split_lists_are_used_when_present() {
    let Some(root) = root() else { return };
    let dir = tempfile::tempdir().unwrap();
    common::copy_tree(&root, dir.path());
    let obj = dir.path().join("data/01");
    std::fs::write(obj.join("test.txt"), "0000\n\n").unwrap();
    std::fs::write(obj.join("train.txt"), "0000\n0004\n").unwrap();
    // Another camera and half-millimetre depth units, to see both are taken from the file.
    std::fs::write(
        obj.join("info.yml"),
        "0: {cam_K: [500.0, 0.0, 320.5, 0.0, 501.0, 240.25, 0.0, 0.0, 1.0], depth_scale: 0.5}\n",
    )
    .unwrap();
    let ape = LinemodPreprocessed::open(dir.path())
        .unwrap()
        .object(1)
        .unwrap();
    assert_eq!(ape.list("test").unwrap(), vec![0]);
    assert_eq!(ape.list("train.txt").unwrap(), vec![0, 4]);
    let f = ape.frame(0, MaskSource::GroundTruth).unwrap();
    assert_eq!(
        (
            f.intrinsics.fx,
            f.intrinsics.fy,
            f.intrinsics.cx,
            f.intrinsics.cy
        ),
        (500.0, 501.0, 320.5, 240.25)
    );
    assert_eq!(f.depth_mm.get_pixel(265, 180).0[0], 508.0);
    // Frame 4 is listed but has no ground truth: the error names gt.yml and the frame.
    let err = ape
        .frame(4, MaskSource::GroundTruth)
        .unwrap_err()
        .to_string();
    assert!(err.contains("gt.yml") && err.contains("frame 4"), "{err}");
}

#[test]
fn benchvise_style_frames_pick_the_folders_object() {
    let Some(root) = root() else { return };
    let dir = tempfile::tempdir().unwrap();
    common::copy_tree(&root, dir.path());
    // Pretend folder 01 is a multi-object scene: another object's entry first.
    let gt = dir.path().join("data/01/gt.yml");
    let text = std::fs::read_to_string(&gt).unwrap();
    let other = "- cam_R_m2c: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n  cam_t_m2c: [1, 2, 900]\n  \
                 obj_bb: [1, 2, 3, 4]\n  obj_id: 5\n";
    std::fs::write(&gt, text.replacen("0:\n", &format!("0:\n{other}"), 1)).unwrap();
    let ape = LinemodPreprocessed::open(dir.path())
        .unwrap()
        .object(1)
        .unwrap();
    assert_eq!(ape.gt()[&0].len(), 2);
    assert_eq!(ape.gt()[&0][0].obj_id, 5);
    let f = ape.frame(0, MaskSource::GroundTruth).unwrap();
    assert_eq!(f.objects.len(), 1);
    assert_eq!(f.objects[0].obj_id, 1);
    assert_eq!(f.objects[0].bbox_xywh, Some([244, 150, 44, 58]));
}
