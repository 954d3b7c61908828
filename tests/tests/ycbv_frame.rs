//! Models moved into YCB-Video's `points.xyz` frame reproduce real YCB-Video frames: each real
//! frame in `shared/real/YCB_Video_Dataset` is re-rendered at its annotated poses with its
//! camera, and the rendered visible masks are compared with the real `label.png` (IoU per
//! object) and the rendered depth with the real depth inside them (median absolute difference).

use std::collections::BTreeMap;

use pam_render::camera::Camera;
use pam_render::frame::{FrameSettings, PreparedScene, SceneGeometry};
use pam_render::library::ModelLibrary;
use pam_render::scene::{Light, LightShape, Material, PlacedObject, SceneLayout, View};
use pam_tests::shared;
use scenes::catalogue::{Catalogue, CatalogueOptions};
use scenes::glam::Vec3;
use scenes::preset::{Integrator, Preset};
use scenes::real::ycbv::YcbVideo;
use scenes::{LoadOptions, Pose};

fn iou(a: &image::GrayImage, b: &image::GrayImage) -> f64 {
    let (mut inter, mut union) = (0u64, 0u64);
    for (x, y) in a.as_raw().iter().zip(b.as_raw()) {
        inter += (*x > 0 && *y > 0) as u64;
        union += (*x > 0 || *y > 0) as u64;
    }
    inter as f64 / union.max(1) as f64
}

/// One view of the real frame's objects at their poses, the world being the camera frame
/// (YCB-Video's poses are model to camera).
fn layout_of(real: &scenes::AnnotatedFrame, index: &BTreeMap<u32, usize>) -> SceneLayout {
    SceneLayout {
        objects: real
            .objects
            .iter()
            .map(|o| PlacedObject {
                model: index[&o.obj_id],
                pose: o.pose,
                annotated: true,
                material: Material::default(),
            })
            .collect(),
        surfaces: Vec::new(),
        views: vec![View {
            camera: Camera::new(real.intrinsics, Pose::IDENTITY),
            lights: vec![Light {
                position_mm: Vec3::ZERO,
                colour: Vec3::ONE,
                intensity: 1.0,
                shape: LightShape::Point,
            }],
            ambient: Vec3::splat(0.3),
        }],
    }
}

#[test]
fn rendered_in_the_points_frame_the_real_frames_match_their_labels_and_depth() {
    let (Some(meshes), Some(root)) = (shared("meshes/ycbv"), shared("real/YCB_Video_Dataset"))
    else {
        return;
    };
    let dataset = YcbVideo::open(&root).unwrap();
    let mut ids = dataset.ids_in("data/0000").unwrap();
    ids.extend(dataset.ids_in("data_syn").unwrap());
    let frames: Vec<_> = ids
        .iter()
        .map(|id| (id, dataset.frame(id).unwrap()))
        .collect();

    // The objects the frames show, moved into the points.xyz frame as a ycbv render moves them.
    let shown: Vec<u32> = {
        let mut v: Vec<u32> = frames
            .iter()
            .flat_map(|(_, f)| f.objects.iter().map(|o| o.obj_id))
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    };
    let options = CatalogueOptions {
        mesh: LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let full = Catalogue::load(&meshes, &options).unwrap();
    let chosen = full
        .iter()
        .filter(|m| shown.contains(&m.id))
        .cloned()
        .collect();
    let mut catalogue = Catalogue::from_models(chosen).unwrap();
    let mesh_frame = catalogue.clone();
    scenes::real::mesh_offset::to_points_frame(&mut catalogue, &root.join("models")).unwrap();
    let index: BTreeMap<u32, usize> = catalogue
        .iter()
        .enumerate()
        .map(|(i, m)| (m.id, i))
        .collect();
    let settings = FrameSettings::from_preset(&Preset::builtin("builtin").unwrap());
    let render = |models: &Catalogue, real: &scenes::AnnotatedFrame| {
        let library = ModelLibrary::build(models.objects.clone(), Vec::new());
        let layout = layout_of(real, &index);
        let geometry = SceneGeometry::new(&layout);
        let prepared = PreparedScene::new(&library, &layout, &geometry, Integrator::Direct);
        prepared
            .render(&layout.views[0], &settings, 0, 0, 0)
            .unwrap()
    };
    // The meshes' own frame misses the labels: the comparison can fail.
    let (_, first) = &frames[0];
    let unmoved = render(&mesh_frame, first);
    for (o, r) in first.objects.iter().zip(&unmoved.annotations) {
        let overlap = iou(&r.mask_visib, &o.mask_visib);
        assert!(
            overlap < 0.5,
            "object {} in the mesh frame: IoU {overlap:.3}",
            o.obj_id
        );
    }

    let mut rows =
        vec!["frame                  object                  IoU   median |dz| mm".to_string()];
    let mut results = Vec::new();
    for (id, real) in &frames {
        let frame = render(&catalogue, real);
        for (o, rendered) in real.objects.iter().zip(&frame.annotations) {
            let overlap = iou(&rendered.mask_visib, &o.mask_visib);
            let mut dz: Vec<f64> = rendered
                .mask_visib
                .as_raw()
                .iter()
                .zip(o.mask_visib.as_raw())
                .zip(frame.depth_mm.as_raw().iter().zip(real.depth_mm.as_raw()))
                .filter(|((r, l), (a, b))| **r > 0 && **l > 0 && **a > 0.0 && **b > 0.0)
                .map(|(_, (a, b))| f64::from(a - b).abs())
                .collect();
            dz.sort_by(f64::total_cmp);
            let median = dz.get(dz.len() / 2).copied().unwrap_or(f64::NAN);
            let name = &catalogue.objects[index[&o.obj_id]].name;
            let label_px = o.mask_visib.as_raw().iter().filter(|&&v| v > 0).count();
            rows.push(format!(
                "{id:<22} {name:<22} {overlap:.3} {median:>8.2}  ({label_px} label px, {} depth px)",
                dz.len()
            ));
            results.push((overlap, median));
        }
    }
    println!("{}", rows.join("\n"));
    for (overlap, median) in &results {
        assert!(*overlap >= 0.9 && *median <= 5.0, "{}", rows.join("\n"));
    }
    assert!(results.len() >= 9, "{} objects", results.len());
}

/// A ycbv render given YCB-Video's models folder writes its models in the points.xyz frame,
/// says so in its settings file, writes BOP's two extra camera files and the symmetries of the
/// listed objects.
#[test]
fn a_ycbv_render_with_points_writes_the_ycbv_frame() {
    let (Some(meshes), Some(root)) = (shared("meshes/ycbv"), shared("real/YCB_Video_Dataset"))
    else {
        return;
    };
    let mut preset = Preset::builtin("ycbv").unwrap();
    preset.objects.select = ["009_gelatin_box", "061_foam_brick"]
        .map(|n| scenes::preset::ObjectRef::Name(n.into()))
        .to_vec();
    preset.objects.targets_per_scene = scenes::preset::Range::new(2, 2);
    preset.objects.distractors_per_scene = scenes::preset::Range::new(0, 0);
    preset.camera.views_per_scene = 1;
    preset.render.image_size_px = Some([160, 120]);
    preset.render.samples_per_pixel = 1;
    let out = tempfile::tempdir().unwrap();
    pam_render::job::run_job(&pam_render::job::JobConfig {
        preset,
        models_dir: Some(meshes),
        points_dir: Some(root.join("models")),
        out: out.path().to_path_buf(),
        split: "train_pbr".into(),
        scenes: 1,
        seed: 2,
        shard: (0, 1),
        resume: false,
        progress: false,
    })
    .unwrap();
    let manifest = std::fs::read_to_string(out.path().join("pam_render.json")).unwrap();
    assert!(manifest.contains("ycbv points.xyz"), "{manifest}");
    for (name, fx) in [("camera_uw.json", 1066.778), ("camera_cmu.json", 1077.836)] {
        let cam = scenes::bop::DatasetCamera::read(&out.path().join(name)).unwrap();
        assert_eq!(
            (cam.fx, cam.width, cam.depth_scale),
            (fx, 640, 0.1),
            "{name}"
        );
    }
    let written = Catalogue::load(out.path(), &Default::default()).unwrap();
    let dataset = YcbVideo::open(&root).unwrap();
    for m in written.iter() {
        // YCB-Video's points lie on the written mesh: the frames agree.
        let points = dataset.points_xyz(&m.name).unwrap();
        let mut d: Vec<f64> = points
            .iter()
            .step_by(10)
            .map(|p| {
                m.mesh
                    .positions
                    .iter()
                    .map(|v| (v.as_dvec3() - *p).length())
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        d.sort_by(f64::total_cmp);
        let median = d[d.len() / 2];
        assert!(median < 2.0, "{}: median {median:.2} mm", m.name);
    }
    // The foam brick is on DenseFusion's and BOP's lists: its half turn is written.
    assert!(written.get(21).unwrap().info.is_symmetric());
    assert!(!written.get(8).unwrap().info.is_symmetric());
}
