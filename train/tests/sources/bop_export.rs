//! `export_bop` writes a real frame as a BOP split that reads back as the same frame: the
//! shared LineMod ape frame, exported and opened as a BOP source.

use pam_train::bop_export::export_bop;
use pam_train::data::{BopSource, FrameSource, LinemodFrames, LinemodSource};
use scenes::catalogue::{Catalogue, CatalogueOptions, ObjectRef};
use scenes::real::MaskSource;

use crate::common;

#[test]
fn an_exported_frame_reads_back_as_the_same_frame() {
    let Some(root) = common::shared("real/Linemod_preprocessed") else {
        return;
    };
    let Some(models) = common::shared("meshes/lm") else {
        return;
    };
    let source =
        LinemodSource::open(&root, &[1], &LinemodFrames::All, MaskSource::GroundTruth).unwrap();
    let options = CatalogueOptions {
        objects: Some(vec![ObjectRef::Id(1)]),
        ..CatalogueOptions::default()
    };
    let catalogue = Catalogue::load(&models, &options).unwrap();
    let out = tempfile::tempdir().unwrap();

    let summary = export_bop(&source, out.path(), "test", Some(&catalogue), false).unwrap();
    assert_eq!(
        (summary.written, summary.kept, summary.instances),
        (1, 0, 1)
    );
    assert!(out.path().join("models/models_info.json").is_file());
    assert!(out.path().join("models/obj_000001.ply").is_file());

    let original = source.frame(0).unwrap();
    let exported = BopSource::open(&summary.split_dir).unwrap();
    assert_eq!(exported.len(), 1);
    let back = exported.frame(0).unwrap();
    assert!(back.rgb.as_raw() == original.rgb.as_raw(), "rgb differs");
    // LineMod's depth is whole millimetres, which 0.1 mm units hold exactly.
    assert!(
        back.depth_mm.as_raw() == original.depth_mm.as_raw(),
        "depth differs"
    );
    assert_eq!(back.intrinsics, original.intrinsics);
    assert_eq!(back.objects.len(), 1);
    let (a, b) = (&back.objects[0], &original.objects[0]);
    assert_eq!(a.obj_id, 1);
    assert!(a.mask_visib == b.mask_visib, "mask differs");
    let r = a.pose.r - b.pose.r;
    let dr = r
        .x_axis
        .abs()
        .max_element()
        .max(r.y_axis.abs().max_element())
        .max(r.z_axis.abs().max_element());
    assert!(dr < 1e-9, "rotation differs by {dr}");
    assert!(
        (a.pose.t_mm - b.pose.t_mm).abs().max_element() < 1e-9,
        "translation differs"
    );

    // A second run keeps the finished frame.
    let again = export_bop(&source, out.path(), "test", None, false).unwrap();
    assert_eq!((again.written, again.kept), (0, 1));
}
