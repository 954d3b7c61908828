//! A real LineMod frame (DenseFusion's `Linemod_preprocessed` data/01, frame 0, the ape)
//! through the LineMod rule: the crop DenseFusion computes for it, and a cloud and a target
//! that agree with the real depth and mask.

use image::{GrayImage, Luma};
use pam_infer::pipeline::PixelBox;
use pam_train::data::{ObjectTable, SampleOptions, sample};
use scenes::bop::DepthMm;
use scenes::catalogue::{Catalogue, CatalogueOptions, ObjectRef};
use scenes::glam::DVec3;
use scenes::{AnnotatedFrame, AnnotatedObject, Intrinsics, Pose};

use crate::common;

/// The frame, with the pose and box of its `gt.yml` (copied here: the test reads no YAML).
fn ape_frame(dir: &std::path::Path) -> AnnotatedFrame {
    let rgb = image::open(dir.join("rgb/0000.png")).unwrap().to_rgb8();
    let depth16 = image::open(dir.join("depth/0000.png")).unwrap().to_luma16();
    let depth_mm = DepthMm::from_fn(640, 480, |u, v| {
        Luma([f32::from(depth16.get_pixel(u, v)[0])])
    });
    // DenseFusion reads the white pixels of the 3-channel mask.
    let mask_rgb = image::open(dir.join("mask/0000.png")).unwrap().to_rgb8();
    let mask_visib = GrayImage::from_fn(640, 480, |u, v| {
        Luma([if mask_rgb.get_pixel(u, v).0 == [255; 3] {
            255
        } else {
            0
        }])
    });
    let pose = Pose::from_row_major(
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
    );
    AnnotatedFrame {
        source: "Linemod_preprocessed/data/01/0000".into(),
        rgb,
        depth_mm,
        intrinsics: Intrinsics::LINEMOD,
        objects: vec![AnnotatedObject {
            obj_id: 1,
            pose,
            mask_visib,
            bbox_xywh: Some([244, 150, 44, 58]),
        }],
    }
}

#[test]
fn real_linemod_frame_gives_densefusions_crop_and_a_consistent_cloud() {
    let (Some(dir), Some(models)) = (
        common::shared("real/Linemod_preprocessed/data/01"),
        common::shared("meshes/lm"),
    ) else {
        return;
    };
    let frame = ape_frame(&dir);
    let options = CatalogueOptions {
        objects: Some(vec![ObjectRef::Id(1)]),
        ..Default::default()
    };
    let catalogue = Catalogue::load(&models, &options).unwrap();
    let objects = ObjectTable::from_catalogue(&catalogue, &[1], 4096, 2).unwrap();
    let s = sample(
        &frame,
        0,
        &objects,
        &SampleOptions::linemod().without_augmentation(),
        11,
    )
    .unwrap();
    // obj_bb [244, 150, 44, 58]: rows 150..208 and columns 244..288 grow to 80 around
    // (179, 266), DenseFusion's crop of this frame.
    assert_eq!(s.crop, PixelBox::new(139, 219, 226, 306));
    assert_eq!(s.image_hw, [80, 80]);
    assert_eq!(s.num_points(), 500);

    // The posed model projects onto the ape's mask.
    let mask = &frame.objects[0].mask_visib;
    let on_mask = s
        .target_m
        .iter()
        .filter(|p| {
            let uv = Intrinsics::LINEMOD
                .project(DVec3::from(p.map(f64::from)))
                .unwrap();
            mask.get_pixel(uv.x.round() as u32, uv.y.round() as u32)[0] != 0
        })
        .count();
    assert!(on_mask >= 450, "{on_mask} of 500 target points on the mask");
    // The measured cloud lies on the posed model: 90% of it within 13 mm of the nearest of
    // the object's 4096 surface points (we measure 9.5 mm: LineMod's Kinect depth is
    // registered to the colour camera within a few mm; a transposed rotation gives 21 mm).
    let pose = frame.objects[0].pose;
    let surface: Vec<DVec3> = objects
        .get(1)
        .unwrap()
        .pool_m
        .iter()
        .map(|m| pose.r * DVec3::from(m.map(f64::from)) + pose.t_mm / 1000.0)
        .collect();
    let mut gaps_m: Vec<f64> = s
        .points_m
        .iter()
        .map(|p| {
            let p = DVec3::from(p.map(f64::from));
            surface
                .iter()
                .map(|q| q.distance(p))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    gaps_m.sort_by(f64::total_cmp);
    assert!(gaps_m[450] < 0.013, "90th percentile gap {} m", gaps_m[450]);
}
