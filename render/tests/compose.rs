//! Scene composition over the built-in procedural shapes: determinism, counts, contact-free
//! resting placement in both modes, camera and light ranges, and a traced view that sees the
//! clutter.

use std::sync::OnceLock;

use glam::DVec3;
use pam_render::accel::{Blas, Instance, SceneAccel};
use pam_render::camera::pose_to_affine;
use pam_render::compose::hulls::{penetration, z_extent};
use pam_render::compose::lights::in_range;
use pam_render::compose::physics::support_gaps;
use pam_render::compose::{Composer, rng, stream, views};
use pam_render::gbuffer::{GBuffer, NO_INSTANCE};
use pam_render::library::ModelLibrary;
use pam_render::scene::{LightShape, SceneLayout};
use scenes::ObjectModel;
use scenes::preset::Preset;
use scenes::procedural::builtin_shapes;

/// All 11 shapes as targets, four of them again as distractors.
fn library() -> &'static ModelLibrary {
    static LIB: OnceLock<ModelLibrary> = OnceLock::new();
    LIB.get_or_init(|| {
        let models: Vec<ObjectModel> = builtin_shapes()
            .into_iter()
            .enumerate()
            .map(|(i, s)| ObjectModel::new(i as u32 + 1, s.name, s.mesh))
            .collect();
        let distractors = models[..4]
            .iter()
            .map(|m| ObjectModel {
                id: m.id + 100,
                ..m.clone()
            })
            .collect();
        ModelLibrary::build(models, distractors)
    })
}

fn composer() -> &'static Composer<'static> {
    static C: OnceLock<Composer<'static>> = OnceLock::new();
    C.get_or_init(|| Composer::new(library()).unwrap())
}

fn preset(name: &str) -> Preset {
    Preset::builtin(name).unwrap()
}

/// Everything of a layout that must repeat, as text (Debug prints f64/f32 round-trip exact).
fn digest(l: &SceneLayout) -> String {
    let tex: Vec<u64> = l
        .surfaces
        .iter()
        .map(|s| {
            let bytes = s
                .mesh
                .texture
                .as_ref()
                .map_or(&[][..], |t| t.image.as_raw());
            rng::hash(&bytes.iter().map(|&b| b as u64).collect::<Vec<_>>())
        })
        .collect();
    format!("{:?}\n{:?}\n{:?}", l.objects, l.views, tex)
}

#[test]
fn same_inputs_same_scene_other_index_other_scene() {
    for name in ["ycbv", "builtin"] {
        let p = preset(name);
        let a = composer().compose(&p, 7, 3).unwrap();
        let b = composer().compose(&p, 7, 3).unwrap();
        assert_eq!(digest(&a), digest(&b), "{name}");
        let c = composer().compose(&p, 7, 4).unwrap();
        assert_ne!(digest(&a), digest(&c), "{name}");
        let d = composer().compose(&p, 8, 3).unwrap();
        assert_ne!(digest(&a), digest(&d), "{name}");
    }
    // A composer built on one thread composes the same scenes.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let single = pool.install(|| {
        let c = Composer::new(library()).unwrap();
        digest(&c.compose(&preset("ycbv"), 7, 3).unwrap())
    });
    assert_eq!(
        single,
        digest(&composer().compose(&preset("ycbv"), 7, 3).unwrap())
    );
}

#[test]
fn counts_are_within_the_preset_ranges() {
    for name in ["builtin", "ycbv"] {
        let p = preset(name);
        let o = &p.objects;
        for scene in 0..4 {
            let l = composer().compose(&p, 1, scene).unwrap();
            let targets = l.objects.iter().filter(|o| o.annotated).count() as u32;
            let distractors = l.objects.len() as u32 - targets;
            // Physics leaves out an object that still misbehaves after its re-drops (rare).
            let slack = (p.scene.placement == scenes::preset::Placement::Physics) as u32;
            assert!(
                (o.targets_per_scene.min.saturating_sub(slack)..=o.targets_per_scene.max)
                    .contains(&targets),
                "{name} scene {scene}: {targets} targets"
            );
            assert!(
                (o.distractors_per_scene.min.saturating_sub(slack)..=o.distractors_per_scene.max)
                    .contains(&distractors),
                "{name} scene {scene}: {distractors} distractors"
            );
            assert_eq!(l.views.len() as u32, p.camera.views_per_scene);
            if !o.repeats {
                let mut ids: Vec<usize> = l
                    .objects
                    .iter()
                    .filter(|o| o.annotated)
                    .map(|o| o.model)
                    .collect();
                ids.sort();
                ids.dedup();
                assert_eq!(ids.len() as u32, targets, "{name}: a target repeats");
            }
            for obj in &l.objects {
                let m = &p.materials;
                assert!(in_range(obj.material.specular as f64, m.specular));
                assert!(in_range(obj.material.roughness as f64, m.roughness));
            }
            // The support first, then the walls when the preset has them.
            assert_eq!(l.surfaces.len(), 1 + p.scene.walls as usize, "{name}");
            assert!(l.surfaces.iter().all(|s| s.mesh.triangles.len() <= 8));
        }
    }
}

/// No two hulls overlap by more than 1 mm, each object touches the ground or another object
/// (within `gap_mm`), and each lies over the support.
fn check_resting(p: &Preset, gap_mm: f64, scenes: std::ops::Range<u64>) {
    let name = &p.name;
    let hulls = composer().hulls();
    let [sx, sy] = p.scene.support_size_mm.map(|s| s / 2.0);
    for scene in scenes {
        let l = composer().compose(p, 11, scene).unwrap();
        let placed: Vec<(usize, scenes::Pose)> =
            l.objects.iter().map(|o| (o.model, o.pose)).collect();
        for (i, (a, pa)) in placed.iter().enumerate() {
            for (b, pb) in &placed[i + 1..] {
                let d = penetration(&hulls[*a], pa, &hulls[*b], pb);
                assert!(
                    d <= 1.0,
                    "{name} scene {scene}: objects {a} and {b} overlap {d} mm"
                );
            }
            let (lo, _) = z_extent(&hulls[*a], pa);
            assert!(
                lo >= -1.0,
                "{name} scene {scene}: object {a} {lo} mm below the support"
            );
            let c = pa.transform_point(hulls[*a].centre_of_mass);
            assert!(
                c.x.abs() <= sx && c.y.abs() <= sy,
                "{name}: object off the support"
            );
        }
        for (i, gap) in support_gaps(hulls, &placed).iter().enumerate() {
            assert!(
                *gap <= gap_mm,
                "{name} scene {scene}: object {i} floats {gap} mm"
            );
        }
    }
}

#[test]
fn physics_objects_rest_without_interpenetrating() {
    check_resting(&preset("ycbv"), 2.0, 0..3);
}

#[test]
fn stable_objects_rest_on_the_support_without_interpenetrating() {
    check_resting(&preset("builtin"), 1e-3, 0..4);
    // LineMod asks for 13 distinct targets; the procedural library has 11.
    let mut lm = preset("lm");
    lm.objects.targets_per_scene = scenes::preset::Range::fixed(8);
    check_resting(&lm, 1e-3, 0..2);
    // Stable placement puts every object on the support itself.
    let l = composer().compose(&preset("builtin"), 11, 0).unwrap();
    for o in &l.objects {
        let (lo, _) = z_extent(&composer().hulls()[o.model], &o.pose);
        assert!(lo.abs() < 1e-3, "lowest point at {lo}");
    }
}

#[test]
fn cameras_and_lights_follow_the_preset() {
    for name in ["builtin", "ycbv"] {
        let p = preset(name);
        let c = &p.camera;
        let l = composer().compose(&p, 5, 2).unwrap();
        for (v, view) in l.views.iter().enumerate() {
            // The layout's camera is the one the view sampler makes from this view's stream.
            let mut s = stream(5, 2, v as u64, rng::purpose::CAMERA);
            let (camera, look_at) = views::sample_view(&p, composer().hulls(), &l.objects, &mut s);
            assert_eq!(format!("{camera:?}"), format!("{:?}", view.camera));
            let eye = camera.centre();
            let offset = eye - look_at;
            assert!(
                in_range(offset.length(), c.distance_mm),
                "{name}: distance {offset}"
            );
            let elevation = (offset.z / offset.length()).asin().to_degrees();
            assert!(
                in_range(elevation, c.elevation_deg),
                "{name}: elevation {elevation}"
            );
            // The look-at point projects to the principal point.
            let k = camera.intrinsics;
            let uv = k
                .project(camera.world_to_camera.transform_point(look_at))
                .unwrap();
            assert!(
                (uv.x - k.cx).abs() < 1e-6 && (uv.y - k.cy).abs() < 1e-6,
                "{uv}"
            );
            // Right-handed OpenCV axes.
            let r = camera.world_to_camera.r;
            assert!((r.determinant() - 1.0).abs() < 1e-9);
            assert!(camera.world_to_camera.orthonormality_error() < 1e-9);
            if c.roll_deg.max.abs() < 90.0 && c.roll_deg.min.abs() < 90.0 {
                assert!(r.row(1).z < 0.0, "image y does not point down the world");
            }
            // The look-at point is near a placed object.
            let near = l
                .objects
                .iter()
                .map(|o| {
                    o.pose
                        .transform_point(composer().hulls()[o.model].centre_of_mass)
                })
                .map(|cm| cm.distance(look_at))
                .fold(f64::INFINITY, f64::min);
            assert!(
                near <= c.look_at_jitter_mm + 1e-6,
                "{name}: look-at {near} mm off"
            );

            let lt = &p.lighting;
            let n = view.lights.len() as u32;
            assert!((lt.count.min..=lt.count.max).contains(&n));
            assert!(in_range(view.ambient.x as f64, lt.ambient));
            for light in &view.lights {
                let off = light.position_mm.as_dvec3() - look_at;
                assert!(in_range(off.length(), lt.distance_mm), "light at {off}");
                let el = (off.z / off.length()).asin().to_degrees();
                assert!(in_range(el, lt.elevation_deg), "light elevation {el}");
                assert!(in_range(light.intensity as f64, lt.intensity));
                for ch in light.colour.to_array() {
                    assert!(in_range(ch as f64, lt.rgb), "colour {}", light.colour);
                }
                match light.shape {
                    LightShape::Point => {
                        assert!(lt.kinds.contains(&scenes::preset::LightKind::Point))
                    }
                    LightShape::Area { size_mm, normal } => {
                        assert!(in_range(size_mm as f64, lt.area_size_mm));
                        assert!(normal.as_dvec3().dot(-off.normalize()) > 0.999);
                    }
                }
            }
        }
    }
}

#[test]
fn a_traced_view_sees_most_targets() {
    let lib = library();
    for name in ["builtin", "ycbv"] {
        let p = preset(name);
        let l = composer().compose(&p, 3, 1).unwrap();
        let surface_blas: Vec<Blas> = l.surfaces.iter().map(|s| Blas::build(&s.mesh)).collect();
        let mut blases: Vec<&Blas> = lib.models.iter().map(|m| &m.blas).collect();
        blases.extend(surface_blas.iter());
        let mut instances: Vec<Instance> = l
            .objects
            .iter()
            .map(|o| Instance {
                blas: o.model,
                model_to_world: pose_to_affine(&o.pose),
            })
            .collect();
        instances.extend((0..l.surfaces.len()).map(|i| Instance {
            blas: lib.models.len() + i,
            model_to_world: glam::Affine3A::IDENTITY,
        }));
        let accel = SceneAccel::build(blases, instances);
        let mut seen_views = 0;
        for view in l.views.iter().take(3) {
            let mut camera = view.camera;
            let k = camera.intrinsics;
            camera.intrinsics = k.scaled(0.25);
            camera.intrinsics.width = k.width / 4;
            camera.intrinsics.height = k.height / 4;
            let g = GBuffer::trace(&accel, &camera);
            let mut pixels = vec![0usize; l.objects.len()];
            for &i in &g.instance {
                if i != NO_INSTANCE && (i as usize) < l.objects.len() {
                    pixels[i as usize] += 1;
                }
            }
            let targets: Vec<usize> = (0..l.objects.len())
                .filter(|&i| l.objects[i].annotated)
                .collect();
            let visible = targets.iter().filter(|&&i| pixels[i] >= 3).count();
            assert!(g.instance.iter().any(|&i| i != NO_INSTANCE));
            if 2 * visible > targets.len() {
                seen_views += 1;
            }
        }
        assert!(
            seen_views >= 2,
            "{name}: most targets hidden in {} of 3 views",
            3 - seen_views
        );
    }
}

#[test]
fn bad_inputs_are_errors() {
    let mut p = preset("ycbv");
    p.objects.targets_per_scene = scenes::preset::Range::new(20, 20);
    let e = composer().compose(&p, 0, 0).unwrap_err().to_string();
    assert!(e.contains("targets"), "{e}");
    let empty = ModelLibrary::build(Vec::new(), Vec::new());
    assert!(
        Composer::new(&empty)
            .unwrap()
            .compose(&preset("builtin"), 0, 0)
            .is_err()
    );
    let flat = scenes::Mesh {
        positions: vec![
            DVec3::ZERO.as_vec3(),
            glam::Vec3::X,
            glam::Vec3::Y,
            glam::Vec3::ONE.with_z(0.0),
        ],
        triangles: vec![[0, 1, 2], [1, 3, 2]],
        ..Default::default()
    };
    let lib = ModelLibrary::build(vec![ObjectModel::new(1, "sheet", flat)], Vec::new());
    let e = Composer::new(&lib).err().unwrap().to_string();
    assert!(e.contains("sheet"), "{e}");
}
