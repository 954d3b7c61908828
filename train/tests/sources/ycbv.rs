//! The YCB-Video source against the shared frames: the frames and instances the reader gives,
//! the frame lists, and poses in the YCB meshes' frame that put a sample's target on the mask.

use std::path::PathBuf;

use pam_train::data::{FrameSource, ObjectTable, SampleOptions, YcbvFrames, YcbvSource, sample};
use scenes::catalogue::{Catalogue, CatalogueOptions, ObjectRef};
use scenes::real::{PoseFrame, YcbVideo};

use super::support::{any_mask, assert_same_frame, fraction_on_mask};
use crate::common;
use crate::common::copy_tree;

fn root() -> Option<PathBuf> {
    common::shared("real/YCB_Video_Dataset")
}

/// The shared frames and their classes (scipy's `cls_indexes`, as scenes' reader tests have
/// them).
const FRAMES: [(&str, &[u32]); 3] = [
    ("data/0000/000001", &[8, 14, 21]),
    ("data/0000/000002", &[8, 14, 21]),
    ("data_syn/000000", &[20, 6, 2, 16, 8, 4]),
];

#[test]
fn all_frames_are_the_readers_frames_and_instances() {
    let Some(root) = root() else { return };
    let source = YcbvSource::with_pose_frame(&root, &YcbvFrames::All, PoseFrame::Points).unwrap();
    let reader = YcbVideo::open(&root).unwrap();
    assert_eq!(source.len(), FRAMES.len());
    for (i, (id, classes)) in FRAMES.iter().enumerate() {
        assert_eq!(source.ids()[i], *id);
        let instances = source.instances(i).unwrap();
        let ids: Vec<u32> = instances.iter().map(|x| x.obj_id).collect();
        assert_eq!(ids, *classes, "{id}");
        assert!(instances.iter().all(|x| x.max_valid_depth_px.is_none()));
        let frame = source.frame(i).unwrap();
        assert_same_frame(&frame, &reader.frame(id).unwrap(), id);
    }
    let err = source.frame(3).unwrap_err().to_string();
    assert!(err.contains("frame 3") && err.contains("3 frames"), "{err}");
}

#[test]
fn an_image_set_lists_its_frames_in_file_order() {
    let Some(root) = root() else { return };
    let dir = tempfile::tempdir().unwrap();
    copy_tree(&root, dir.path());
    std::fs::write(
        dir.path().join("image_sets/train.txt"),
        "data_syn/000000\n\ndata/0000/000002\n",
    )
    .unwrap();
    let frames = YcbvFrames::parse("train");
    assert_eq!(frames, YcbvFrames::ImageSet("train".into()));
    let source = YcbvSource::with_pose_frame(dir.path(), &frames, PoseFrame::Points).unwrap();
    assert_eq!(source.ids(), ["data_syn/000000", "data/0000/000002"]);
    let ids: Vec<u32> = source
        .frame(0)
        .unwrap()
        .objects
        .iter()
        .map(|o| o.obj_id)
        .collect();
    assert_eq!(ids, FRAMES[2].1);
    // A missing image set is an error naming its file.
    let err = YcbvSource::with_pose_frame(
        dir.path(),
        &YcbvFrames::parse("keyframe"),
        PoseFrame::Points,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("keyframe.txt"), "{err}");
    assert_eq!(YcbvFrames::parse("all"), YcbvFrames::All);
}

/// The YCB meshes of the real frames' classes (gelatin box, mug, foam brick).
fn real_classes_catalogue() -> Option<Catalogue> {
    let meshes = common::shared("meshes/ycbv")?;
    let options = CatalogueOptions {
        objects: Some([8, 14, 21].map(ObjectRef::Id).to_vec()),
        mesh: scenes::LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    };
    Some(Catalogue::load(&meshes, &options).unwrap())
}

#[test]
fn mesh_frame_poses_put_the_samples_target_on_the_mask() {
    let (Some(root), Some(catalogue)) = (root(), real_classes_catalogue()) else {
        return;
    };
    let real = YcbvFrames::Ids(vec![FRAMES[0].0.into(), FRAMES[1].0.into()]);
    let source = YcbvSource::open(&root, &real, &catalogue).unwrap();
    let PoseFrame::Mesh(offsets) = source.dataset().pose_frame().clone() else {
        panic!("open() reads poses in the mesh frame");
    };
    assert_eq!(offsets.keys().copied().collect::<Vec<_>>(), [8, 14, 21]);
    // Offsets computed once serve another source: the same poses.
    let again =
        YcbvSource::with_pose_frame(&root, &real, PoseFrame::Mesh(offsets.clone())).unwrap();
    let points = YcbvSource::with_pose_frame(&root, &real, PoseFrame::Points).unwrap();
    let objects = ObjectTable::from_catalogue(&catalogue, &[8, 14, 21], 2048, 5).unwrap();
    let options = SampleOptions {
        num_points: 500,
        ..SampleOptions::ycb().without_augmentation()
    };
    for i in 0..source.len() {
        let frame = source.frame(i).unwrap();
        assert_same_frame(&frame, &again.frame(i).unwrap(), "offsets passed in");
        let in_points = points.frame(i).unwrap();
        let any = any_mask(&frame);
        for (j, o) in frame.objects.iter().enumerate() {
            // pose_mesh = pose_points ∘ offset, by the definition of the offset.
            let expected = in_points.objects[j].pose.compose(&offsets[&o.obj_id]);
            assert!(o.pose.t_mm.distance(expected.t_mm) < 1e-9);
            let s = sample(&frame, j, &objects, &options, 7).unwrap();
            let own = fraction_on_mask(&frame, &s.target_m, &o.mask_visib);
            let on_any = fraction_on_mask(&frame, &s.target_m, &any);
            // The same mesh points with the files' own poses (points.xyz frame).
            let wrong = sample(&in_points, j, &objects, &options, 7).unwrap();
            let wrong_own = fraction_on_mask(&in_points, &wrong.target_m, &o.mask_visib);
            println!(
                "{} cls {:2}: target on own mask {own:.3}, on any mask {on_any:.3}; \
                 with the points.xyz-frame pose {wrong_own:.3}",
                source.ids()[i],
                o.obj_id
            );
            // The mug (14) is partly hidden by the foam brick: 0.74 of YCB-Video's own
            // points fall on its label, 0.99 on some label.
            let min_own = if o.obj_id == 14 { 0.7 } else { 0.9 };
            assert!(own > min_own, "cls {}: {own}", o.obj_id);
            assert!(on_any > 0.9, "cls {}: {on_any}", o.obj_id);
            // The check tells the frames apart: the points.xyz-frame pose puts 0.47-0.63 of
            // the mesh's points on the mask.
            assert!(wrong_own < own - 0.15, "cls {}: {wrong_own}", o.obj_id);
        }
    }
    // The synthetic frame shows classes without an offset: an error naming one, not a pose
    // silently left in the other frame.
    let syn = YcbvSource::with_pose_frame(
        &root,
        &YcbvFrames::Ids(vec![FRAMES[2].0.into()]),
        PoseFrame::Mesh(offsets),
    )
    .unwrap();
    let err = syn.frame(0).unwrap_err().to_string();
    assert!(err.contains("no mesh offset"), "{err}");
}
