//! The LineMod source against the shared ape frame (`Linemod_preprocessed/data/01`, frame 0):
//! the frames and instances the reader gives, the lists and masks it is asked for, and a
//! sample whose target lies on the ape's mask.

use std::path::PathBuf;

use pam_train::data::{
    FrameSource, LinemodFrames, LinemodSource, ObjectTable, SampleOptions, sample,
};
use scenes::Pose;
use scenes::catalogue::{Catalogue, CatalogueOptions, ObjectRef};
use scenes::real::{LinemodPreprocessed, MaskSource};

use super::support::{assert_same_frame, fraction_on_mask};
use crate::common;
use crate::common::copy_tree;

fn root() -> Option<PathBuf> {
    common::shared("real/Linemod_preprocessed")
}

/// `gt.yml`'s frame 0 of object 01, copied here (the test reads no YAML).
fn ape_pose() -> Pose {
    Pose::from_row_major(
        [
            0.09630630,
            0.99404401,
            0.05100790,
            0.57332098,
            -0.01350810,
            -0.81922001,
            -0.81365103,
            0.10814000,
            -0.57120699,
        ],
        [-105.35775150, -117.52119142, 1014.87701320],
    )
}

#[test]
fn all_frames_are_the_readers_frames_with_the_folders_object() {
    let Some(root) = root() else { return };
    let source =
        LinemodSource::open(&root, &[], &LinemodFrames::All, MaskSource::GroundTruth).unwrap();
    assert_eq!(source.len(), 1);
    assert_eq!(source.frame_id(0), Some((1, 0)));
    let instances = source.instances(0).unwrap();
    assert_eq!(instances.len(), 1);
    assert_eq!(instances[0].obj_id, 1);
    let frame = source.frame(0).unwrap();
    let reader = LinemodPreprocessed::open(&root).unwrap().object(1).unwrap();
    assert_same_frame(
        &frame,
        &reader.frame(0, MaskSource::GroundTruth).unwrap(),
        "ape",
    );
    assert_eq!(frame.objects[0].pose, ape_pose());
    assert_eq!(frame.objects[0].bbox_xywh, Some([244, 150, 44, 58]));
}

#[test]
fn segnet_masks_replace_the_ground_truth_and_its_box() {
    let Some(root) = root() else { return };
    let source = LinemodSource::open(&root, &[1], &LinemodFrames::All, MaskSource::SegNet).unwrap();
    assert_eq!(source.mask_source(), MaskSource::SegNet);
    let frame = source.frame(0).unwrap();
    let segnet = image::open(root.join("segnet_results/01_label/0000_label.png"))
        .unwrap()
        .to_luma8();
    let o = &frame.objects[0];
    assert_eq!(o.bbox_xywh, None);
    for (x, y, m) in o.mask_visib.enumerate_pixels() {
        let expected = if segnet.get_pixel(x, y).0[0] == 255 {
            255
        } else {
            0
        };
        assert_eq!(m.0[0], expected, "pixel ({x}, {y})");
    }
    assert_eq!(o.pose, ape_pose());
}

#[test]
fn lists_pick_the_frames_and_missing_files_are_named() {
    let Some(root) = root() else { return };
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&root, dir.path());
    let ape = dir.path().join("data/01");
    std::fs::write(ape.join("train.txt"), "0000\n").unwrap();
    std::fs::write(ape.join("test.txt"), "\n").unwrap();
    let open = |frames: &str| {
        LinemodSource::open(
            dir.path(),
            &[1],
            &LinemodFrames::parse(frames),
            MaskSource::GroundTruth,
        )
    };
    assert_eq!(open("train").unwrap().len(), 1);
    assert_eq!(open("test").unwrap().len(), 0);
    let err = open("valid").unwrap_err().to_string();
    assert!(err.contains("valid.txt"), "{err}");
    // An object without a folder: the error names its gt.yml.
    let err = LinemodSource::open(
        dir.path(),
        &[2],
        &LinemodFrames::All,
        MaskSource::GroundTruth,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("02") && err.contains("gt.yml"), "{err}");
    assert_eq!(LinemodFrames::parse("all"), LinemodFrames::All);
}

#[test]
fn a_sample_of_the_source_puts_the_target_on_the_apes_mask() {
    let (Some(root), Some(models)) = (root(), common::shared("meshes/lm")) else {
        return;
    };
    let options = CatalogueOptions {
        objects: Some(vec![ObjectRef::Id(1)]),
        ..Default::default()
    };
    let catalogue = Catalogue::load(&models, &options).unwrap();
    let objects = ObjectTable::from_catalogue(&catalogue, &[1], 4096, 2).unwrap();
    let source =
        LinemodSource::open(&root, &[1], &LinemodFrames::All, MaskSource::GroundTruth).unwrap();
    let frame = source.frame(0).unwrap();
    let s = sample(
        &frame,
        0,
        &objects,
        &SampleOptions::linemod().without_augmentation(),
        11,
    )
    .unwrap();
    assert_eq!(s.obj_id, 1);
    let on = fraction_on_mask(&frame, &s.target_m, &frame.objects[0].mask_visib);
    assert!(on >= 0.9, "{on} of the target points on the mask");
}
