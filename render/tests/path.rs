//! The path tracer against answers computed without it: furnaces (a convex Lambertian box in
//! a constant environment renders at albedo times radiance; a white GGX conductor reflects
//! its directional albedo, integrated here by quadrature), a diffuse plane under a square
//! light against Lambert's polygon formula, the direct shader's brightness convention, Monte
//! Carlo convergence, and the same bytes for any thread count.

use std::f64::consts::PI;

use glam::{Affine3A, DVec3, Vec3};
use pam_render::accel::WorldBvh;
use pam_render::camera::Camera;
use pam_render::gbuffer::{GBuffer, NO_INSTANCE};
use pam_render::pbr::environment::EnvironmentMap;
use pam_render::pbr::light_set::LightSet;
use pam_render::pbr::path::{PathSettings, render_view};
use pam_render::scene::{Light, LightShape, Material, View};
use scenes::{Intrinsics, Mesh};

mod common;
use common::{PlacedScene, look_at, polygon_irradiance};

const LAMBERT: Material = Material {
    specular: 0.0,
    roughness: 0.5,
    tint: Vec3::ONE,
    metallic: 0.0,
};

fn white(mut m: Mesh) -> Mesh {
    m.colors = Some(vec![[255, 255, 255]; m.positions.len()]);
    m
}

fn camera(w: u32, h: u32, f: f64, eye: DVec3, target: DVec3) -> Camera {
    let k = Intrinsics {
        fx: f,
        fy: f,
        cx: (w as f64 - 1.0) / 2.0,
        cy: (h as f64 - 1.0) / 2.0,
        width: w,
        height: h,
    };
    Camera::new(k, look_at(eye, target))
}

fn view(camera: Camera, lights: Vec<Light>) -> View {
    View {
        camera,
        lights,
        ambient: Vec3::ZERO,
    }
}

fn render(
    scene: &PlacedScene,
    view: &View,
    lights: &LightSet,
    s: &PathSettings,
    seed: u64,
) -> Vec<Vec3> {
    scene.with_accel(|accel, shading| {
        let world = WorldBvh::build(accel);
        render_view(accel, &world, shading, view, lights, s, seed).unwrap()
    })
}

fn gbuffer(scene: &PlacedScene, view: &View) -> GBuffer {
    scene.with_accel(|accel, _| GBuffer::trace(accel, &view.camera))
}

/// Pixels whose 3x3 neighbourhood all sees instance 0 (no edge pixels, which blend).
fn interior(g: &GBuffer) -> Vec<usize> {
    let (w, h) = (g.width as i64, g.height as i64);
    (0..g.len())
        .filter(|&i| {
            let (u, v) = (i as i64 % w, i as i64 / w);
            (-1..=1).all(|dv| {
                (-1..=1).all(|du| {
                    let (x, y) = (u + du, v + dv);
                    x >= 0 && y >= 0 && x < w && y < h && g.instance[(y * w + x) as usize] == 0
                })
            })
        })
        .collect()
}

fn settings(spp: u32, max_depth: u32) -> PathSettings {
    PathSettings {
        samples_per_pixel: spp,
        max_depth,
        ..Default::default()
    }
}

#[test]
fn a_lambertian_box_in_a_constant_environment_renders_albedo_times_radiance() {
    let albedo = Vec3::new(0.8, 0.5, 0.2);
    let scene = PlacedScene {
        meshes: vec![white(common::faceted_box_mesh(Vec3::splat(100.0)))],
        placed: vec![(
            0,
            Affine3A::IDENTITY,
            Material {
                tint: albedo,
                ..LAMBERT
            },
        )],
    };
    let v = view(
        camera(48, 48, 90.0, DVec3::new(600.0, -500.0, 400.0), DVec3::ZERO),
        vec![],
    );
    let sky = Vec3::new(1.0, 0.8, 0.6);
    let lights = LightSet::new(vec![], Some(EnvironmentMap::constant(sky)));
    let g = gbuffer(&scene, &v);
    let inside = interior(&g);
    assert!(inside.len() > 300, "{} interior pixels", inside.len());
    for depth in [2, 8] {
        let img = render(&scene, &v, &lights, &settings(64, depth), 1);
        let mean = inside.iter().map(|&i| img[i]).sum::<Vec3>() / inside.len() as f32;
        let want = albedo * sky;
        let rel = (mean - want).abs() / want;
        assert!(
            rel.max_element() < 0.01,
            "depth {depth}: mean {mean} against {want}"
        );
        let worst = inside
            .iter()
            .map(|&i| ((img[i] - want).abs() / want).max_element())
            .fold(0.0f32, f32::max);
        assert!(worst < 0.2, "depth {depth}: a pixel is {worst} off");
        // What escapes shows the environment.
        let sky_px = (0..g.len())
            .find(|&i| g.instance[i] == NO_INSTANCE)
            .unwrap();
        assert!((img[sky_px] - sky).abs().max_element() < 1e-5);
    }
}

/// `∫ f(wo, wi) cos θi dωi` of a white GGX conductor (F = 1) at `theta_o`, from the
/// formulas of Walter et al. written out here, by the midpoint rule over the half vectors
/// in the variables that make `D cos θh` uniform.
fn conductor_albedo(roughness: f64, theta_o: f64) -> f64 {
    let a = roughness * roughness;
    let wo = DVec3::new(theta_o.sin(), 0.0, theta_o.cos());
    let lambda = |w: DVec3| {
        let t2 = (1.0 - w.z * w.z).max(0.0) / (w.z * w.z);
        0.5 * (-1.0 + (1.0 + a * a * t2).sqrt())
    };
    let n = 1200;
    let mut sum = 0.0;
    for i in 0..n {
        let xi = (i as f64 + 0.5) / n as f64;
        let th = (a * (xi / (1.0 - xi)).sqrt()).atan();
        for j in 0..n {
            let phi = 2.0 * PI * (j as f64 + 0.5) / n as f64;
            let h = DVec3::new(th.sin() * phi.cos(), th.sin() * phi.sin(), th.cos());
            let oh = wo.dot(h);
            let wi = 2.0 * oh * h - wo;
            if oh <= 0.0 || wi.z <= 0.0 {
                continue;
            }
            // f cos / (D cos θh) with dωi = 4 (wo.h) dωh and f = D G2 / (4 cos θo cos θi).
            let g2 = 1.0 / (1.0 + lambda(wo) + lambda(wi));
            sum += g2 * oh / (wo.z * h.z);
        }
    }
    sum / (n * n) as f64
}

#[test]
fn a_white_ggx_conductor_reflects_its_directional_albedo_of_a_constant_environment() {
    let theta = 45f64.to_radians();
    let eye = DVec3::new(0.0, -theta.sin(), theta.cos()) * 1000.0;
    // A 0.2-degree field of view, so every pixel sees the plane at 45 degrees.
    let v = view(camera(16, 16, 4000.0, eye, DVec3::ZERO), vec![]);
    let lights = LightSet::new(vec![], Some(EnvironmentMap::constant(Vec3::ONE)));
    for roughness in [0.05f32, 0.3, 0.6, 1.0] {
        let scene = PlacedScene {
            meshes: vec![white(common::plane_mesh(5000.0))],
            placed: vec![(
                0,
                Affine3A::IDENTITY,
                Material {
                    metallic: 1.0,
                    roughness,
                    ..LAMBERT
                },
            )],
        };
        let img = render(&scene, &v, &lights, &settings(256, 2), 3);
        let mean = img.iter().map(|p| f64::from(p.x)).sum::<f64>() / img.len() as f64;
        let want = conductor_albedo(f64::from(roughness), theta);
        assert!(
            (mean - want).abs() < 0.01 * want,
            "roughness {roughness}: {mean} against {want}"
        );
        assert!(
            mean <= 1.0 + 1e-3,
            "roughness {roughness} reflects {mean} > 1"
        );
        if roughness <= 0.05 {
            assert!(mean > 0.995, "a near-mirror conductor reflects {mean}");
        }
    }
}

#[test]
fn a_diffuse_plane_under_a_square_light_gets_lamberts_irradiance() {
    let albedo = 0.7f32;
    let scene = PlacedScene {
        meshes: vec![white(common::plane_mesh(3000.0))],
        placed: vec![(
            0,
            Affine3A::IDENTITY,
            Material {
                tint: Vec3::splat(albedo),
                ..LAMBERT
            },
        )],
    };
    let (size, height, intensity) = (300.0f32, 500.0f32, 0.8f32);
    let light = Light {
        position_mm: Vec3::new(0.0, 0.0, height),
        colour: Vec3::ONE,
        intensity,
        shape: LightShape::Area {
            size_mm: size,
            normal: Vec3::NEG_Z,
        },
    };
    let v = view(
        camera(48, 36, 40.0, DVec3::new(0.0, -1400.0, 700.0), DVec3::ZERO),
        vec![light],
    );
    let lights = LightSet::from_view(&v.lights, v.ambient);
    let img = render(&scene, &v, &lights, &settings(64, 6), 5);
    let g = gbuffer(&scene, &v);
    // The light's radiance at the direct shader's brightness (see `light_set`).
    let radiance = PI * 1.0e6 * f64::from(intensity) / f64::from(size * size);
    let s = f64::from(size) / 2.0;
    let h = f64::from(height);
    // Lambert's formula takes the corners counter-clockwise seen from the lit point.
    let corners = [
        DVec3::new(-s, -s, h),
        DVec3::new(s, -s, h),
        DVec3::new(s, s, h),
        DVec3::new(-s, s, h),
    ];
    let c2w = v.camera.camera_to_world();
    let (mut sum_rel, mut count, mut worst) = (0.0, 0, 0.0f64);
    for (i, &pixel) in img.iter().enumerate() {
        if g.instance[i] != 0 {
            continue;
        }
        let (u, vv) = ((i as u32 % g.width) as f64, (i as u32 / g.width) as f64);
        let ray = v.camera.ray(&c2w, u, vv);
        let p = Vec3::from(ray.origin + ray.direction * g.depth_mm[i]).as_dvec3();
        if p.truncate().length() > 900.0 {
            continue;
        }
        let e = polygon_irradiance(radiance, p, DVec3::Z, &corners);
        let want = f64::from(albedo) / PI * e;
        let rel = (f64::from(pixel.x) - want) / want;
        sum_rel += rel;
        worst = worst.max(rel.abs());
        count += 1;
    }
    assert!(count > 200, "{count} pixels on the lit plane");
    assert!(
        (sum_rel / count as f64).abs() < 0.01,
        "mean relative error {}",
        sum_rel / count as f64
    );
    assert!(worst < 0.15, "worst pixel {worst}");
}

#[test]
fn a_point_light_at_1m_lights_a_white_plane_to_full_scale_as_in_the_direct_shader() {
    let scene = PlacedScene {
        meshes: vec![white(common::plane_mesh(3000.0))],
        placed: vec![(0, Affine3A::IDENTITY, LAMBERT)],
    };
    let light = Light {
        position_mm: Vec3::new(0.0, 0.0, 1000.0),
        colour: Vec3::ONE,
        intensity: 1.0,
        shape: LightShape::Point,
    };
    // Straight down the light's axis, from beside the light.
    let v = view(
        camera(
            9,
            9,
            2000.0,
            DVec3::new(0.0, -1.0, 1000.0),
            DVec3::new(0.0, 0.0, 0.0),
        ),
        vec![light],
    );
    let lights = LightSet::from_view(&v.lights, v.ambient);
    let img = render(&scene, &v, &lights, &settings(4, 2), 7);
    let centre = img[4 * 9 + 4];
    assert!((centre - Vec3::ONE).abs().max_element() < 2e-3, "{centre}");
}

/// A box on a floor under a square light and a dim sky: light that bounces.
fn bounce_scene() -> (PlacedScene, View, LightSet) {
    let mut floor = white(common::plane_mesh(1500.0));
    floor.colors = Some(vec![[200, 180, 160]; 4]);
    let scene = PlacedScene {
        meshes: vec![white(common::faceted_box_mesh(Vec3::splat(80.0))), floor],
        placed: vec![
            (
                0,
                Affine3A::from_translation(Vec3::new(0.0, 0.0, 80.0)),
                Material {
                    specular: 0.5,
                    roughness: 0.4,
                    ..LAMBERT
                },
            ),
            (1, Affine3A::IDENTITY, LAMBERT),
        ],
    };
    let light = Light {
        position_mm: Vec3::new(150.0, -100.0, 600.0),
        colour: Vec3::ONE,
        intensity: 0.5,
        shape: LightShape::Area {
            size_mm: 200.0,
            normal: Vec3::NEG_Z,
        },
    };
    let mut v = view(
        camera(
            32,
            24,
            30.0,
            DVec3::new(500.0, -600.0, 400.0),
            DVec3::new(0.0, 0.0, 60.0),
        ),
        vec![light],
    );
    v.ambient = Vec3::splat(0.05);
    let lights = LightSet::from_view(&v.lights, v.ambient);
    (scene, v, lights)
}

fn rmse(a: &[Vec3], b: &[Vec3]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| f64::from((*x - *y).length_squared()))
        .sum();
    (sum / a.len() as f64).sqrt()
}

#[test]
fn the_error_halves_as_the_samples_quadruple() {
    let (scene, v, lights) = bounce_scene();
    // The reference uses other sequences (another seed), so its own error is independent.
    let reference = render(&scene, &v, &lights, &settings(4096, 4), 99);
    // The RMS error over eight seeds: one image's is itself a noisy estimate.
    let errors: Vec<f64> = [4, 16, 64]
        .iter()
        .map(|&spp| {
            let mse: f64 = (1..=8)
                .map(|seed| {
                    rmse(
                        &render(&scene, &v, &lights, &settings(spp, 4), seed),
                        &reference,
                    )
                    .powi(2)
                })
                .sum();
            (mse / 8.0).sqrt()
        })
        .collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!(ratio > 1.7, "errors {errors:?}: ratio {ratio} as spp x4");
    }
}

#[test]
fn same_seed_same_bytes_for_any_thread_count() {
    let (scene, v, lights) = bounce_scene();
    let run = |threads: usize, seed: u64| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &v, &lights, &settings(8, 5), seed))
    };
    let one = run(1, 11);
    assert_eq!(one, run(3, 11), "1 and 3 threads differ");
    assert_ne!(one, run(2, 12), "the seed changes nothing");
}

#[test]
fn bad_settings_are_errors_naming_the_field() {
    let (scene, v, lights) = bounce_scene();
    for (s, field) in [
        (settings(0, 4), "samples_per_pixel"),
        (settings(4, 0), "max_depth"),
        (settings(4, 65), "max_depth"),
    ] {
        let err = scene
            .with_accel(|accel, shading| {
                let world = WorldBvh::build(accel);
                render_view(accel, &world, shading, &v, &lights, &s, 1)
            })
            .unwrap_err()
            .to_string();
        assert!(err.contains(field), "{err}");
    }
}
