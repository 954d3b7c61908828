//! `export-mitsuba` writes the frame it names: every instance's mesh in world millimetres, the
//! lights, the camera's principal point, and pam's own render equal to a dataset run's linear
//! EXR of the same frame.

use pam_render::export_mitsuba::{ExportConfig, export_mitsuba, make_lambertian};
use pam_render::frame::with_scene;
use pam_render::job::{JobConfig, run_job};
use scenes::mesh::{LoadOptions, Mesh};
use scenes::preset::{Integrator, Preset};

fn preset() -> Preset {
    let mut p = Preset::builtin("builtin").unwrap();
    p.render.image_size_px = Some([80, 60]);
    p.render.integrator = Integrator::Path;
    p.render.samples_per_pixel = 4;
    p.render.max_depth = 3;
    p.camera.views_per_scene = 2;
    p
}

#[test]
fn the_export_holds_the_frames_meshes_lights_and_camera_and_pams_render_of_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("frame");
    let cfg = ExportConfig {
        preset: preset(),
        models_dir: None,
        seed: 5,
        scene: 1,
        view: 1,
        out: out.clone(),
        mitsuba_spp: 64,
        render_spp: Some(4),
    };
    let summary = export_mitsuba(&cfg).unwrap();
    let xml = std::fs::read_to_string(out.join("scene.xml")).unwrap();

    with_scene(&cfg.preset, None, 5, 1, |_, layout, prepared| {
        assert_eq!(summary.instances, prepared.instances.len());
        // Each PLY is its instance's mesh in world coordinates.
        for (i, inst) in prepared.instances.iter().enumerate() {
            let name = format!("meshes/{i:03}.ply");
            assert!(xml.contains(&name), "{name} is not in scene.xml");
            let m = Mesh::load(&out.join(&name), &LoadOptions::default()).unwrap();
            assert_eq!(m.triangles, inst.mesh.triangles);
            for (a, b) in m.positions.iter().zip(&inst.mesh.positions) {
                let want = inst.model_to_world.transform_point3(*b);
                assert!((*a - want).length() < 1e-3, "{name}: {a} against {want}");
            }
        }
        let view = &layout.views[1];
        let points = view
            .lights
            .iter()
            .filter(|l| matches!(l.shape, pam_render::scene::LightShape::Point))
            .count();
        assert_eq!(xml.matches("<emitter type=\"point\"").count(), points);
        assert_eq!(
            xml.matches("<emitter type=\"area\"").count(),
            view.lights.len() - points
        );
        assert_eq!(
            xml.matches("<emitter type=\"constant\"").count(),
            usize::from(view.ambient.max_element() > 0.0)
        );
        // The principal point: Mitsuba's offsets are fractions of the film, left and up.
        let k = &view.camera.intrinsics;
        let off_x = -(k.cx + 0.5 - k.width as f64 / 2.0) / k.width as f64;
        assert!(xml.contains(&format!(
            "name=\"principal_point_offset_x\" value=\"{off_x:.9}\""
        )));
        Ok(())
    })
    .unwrap();
    assert!(xml.contains("<integer name=\"max_depth\" value=\"3\"/>"));
    assert!(xml.contains("<rfilter type=\"box\"/>"));

    // pam.exr is what a dataset run writes as this frame's rgb_linear.
    let mut p = preset();
    p.render.rgb_linear_exr = true;
    let job = JobConfig {
        preset: p,
        models_dir: None,
        points_dir: None,
        out: dir.path().join("dataset"),
        split: "train_pbr".into(),
        scenes: 2,
        seed: 5,
        shard: (0, 1),
        resume: false,
        progress: false,
    };
    run_job(&job).unwrap();
    let run = scenes::bop::read_rgb_linear_exr(
        &dir.path()
            .join("dataset/train_pbr/000001/rgb_linear/000001.exr"),
    )
    .unwrap();
    let exported = scenes::bop::read_rgb_linear_exr(&out.join("pam.exr")).unwrap();
    assert_eq!(run, exported);
}

#[test]
fn lambert_makes_every_surface_diffuse_and_a_missing_view_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let mut p = preset();
    make_lambertian(&mut p);
    let mut cfg = ExportConfig {
        preset: p,
        models_dir: None,
        seed: 5,
        scene: 0,
        view: 0,
        out: dir.path().to_path_buf(),
        mitsuba_spp: 16,
        render_spp: None,
    };
    export_mitsuba(&cfg).unwrap();
    let xml = std::fs::read_to_string(dir.path().join("scene.xml")).unwrap();
    assert!(!xml.contains("principled"), "a non-Lambertian surface");
    assert!(xml.contains("<bsdf type=\"diffuse\">"));
    cfg.view = 2;
    let err = export_mitsuba(&cfg).unwrap_err().to_string();
    assert!(err.contains("--view 2") && err.contains("2 views"), "{err}");
    cfg.view = 0;
    cfg.mitsuba_spp = 0;
    let err = export_mitsuba(&cfg).unwrap_err().to_string();
    assert!(
        err.contains("--spp 0") && err.contains("at least 1"),
        "{err}"
    );
}
