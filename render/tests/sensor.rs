//! Sensor realism: a clean sensor changes nothing; depth noise has the configured sigma;
//! grazing, edge, range and random dropout remove the pixels they should and only those;
//! RGB noise, gains and blur behave as configured; everything is deterministic.

use glam::{Affine3A, DMat3, DVec3, Quat, Vec3};
use pam_render::accel::{Blas, Instance, SceneAccel};
use pam_render::camera::Camera;
use pam_render::gbuffer::GBuffer;
use pam_render::scene::{Material, ShadingInstance};
use pam_render::sensor::{noisy_depth, noisy_rgb};
use scenes::preset::{DepthNoiseModel, DepthSensor, Range, RgbSensor, Sensor};
use scenes::{Intrinsics, Mesh, Pose};

mod common;
use common::{box_mesh, plane_mesh};

fn camera(w: u32, h: u32, f: f64, eye: DVec3, target: DVec3) -> Camera {
    let z = (target - eye).normalize();
    let up = if z.cross(DVec3::Z).length() < 1e-9 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let x = z.cross(up).normalize();
    let r = DMat3::from_cols(x, z.cross(x), z).transpose();
    let k = Intrinsics {
        fx: f,
        fy: f,
        cx: (w as f64 - 1.0) / 2.0,
        cy: (h as f64 - 1.0) / 2.0,
        width: w,
        height: h,
    };
    Camera::new(k, Pose::new(r, -(r * eye)))
}

/// Traces `meshes` placed by `placed` and hands the G-buffer and shading instances to `f`.
fn with_scene<R>(
    meshes: &[Mesh],
    placed: &[(usize, Affine3A)],
    cam: &Camera,
    f: impl FnOnce(&GBuffer, &[ShadingInstance]) -> R,
) -> R {
    let blases: Vec<Blas> = meshes.iter().map(Blas::build).collect();
    let accel = SceneAccel::build(
        blases.iter().collect(),
        placed
            .iter()
            .map(|&(blas, model_to_world)| Instance {
                blas,
                model_to_world,
            })
            .collect(),
    );
    let inst: Vec<ShadingInstance> = placed
        .iter()
        .map(|&(m, model_to_world)| ShadingInstance {
            mesh: &meshes[m],
            model_to_world,
            material: Material::default(),
        })
        .collect();
    f(&GBuffer::trace(&accel, cam), &inst)
}

fn gaussian(sigma: f64, exponent: f64) -> DepthSensor {
    DepthSensor {
        noise: DepthNoiseModel::Gaussian,
        sigma_at_1m_mm: sigma,
        sigma_z_exponent: exponent,
        ..Default::default()
    }
}

/// Mean and standard deviation.
fn moments(x: &[f64]) -> (f64, f64) {
    let m = x.iter().sum::<f64>() / x.len() as f64;
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64;
    (m, var.sqrt())
}

fn overhead(z: f64) -> Camera {
    camera(128, 96, 100.0, DVec3::new(0.0, 0.0, z), DVec3::ZERO)
}

fn box_on_plane() -> (Vec<Mesh>, Vec<(usize, Affine3A)>, Camera) {
    let cam = camera(
        120,
        90,
        250.0,
        DVec3::new(-300.0, -450.0, 500.0),
        DVec3::new(0.0, 0.0, 30.0),
    );
    let placed = vec![
        (0, Affine3A::IDENTITY),
        (1, Affine3A::from_translation(Vec3::new(0.0, 0.0, 50.0))),
    ];
    (
        vec![plane_mesh(1000.0), box_mesh(Vec3::splat(50.0))],
        placed,
        cam,
    )
}

#[test]
fn a_clean_sensor_is_the_identity() {
    let (meshes, placed, cam) = box_on_plane();
    let clean = Sensor::default();
    with_scene(&meshes, &placed, &cam, |g, inst| {
        let d = noisy_depth(g, inst, &cam, &clean.depth, 7).unwrap();
        assert!(
            d.iter()
                .zip(&g.depth_mm)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let rgb: Vec<Vec3> = (0..g.len())
            .map(|i| Vec3::splat(i as f32 / g.len() as f32))
            .collect();
        let out = noisy_rgb(&rgb, g.width, g.height, &clean.rgb, 7).unwrap();
        assert_eq!(out, rgb);
    });
}

#[test]
fn depth_noise_has_the_configured_sigma() {
    for (z, sigma, exponent) in [(1500.0, 2.0, 2.0), (1500.0, 1.0, 1.0), (700.0, 3.0, 0.0)] {
        let cam = overhead(z);
        let expect = sigma * (z / 1000.0f64).powf(exponent);
        with_scene(
            &[plane_mesh(3000.0)],
            &[(0, Affine3A::IDENTITY)],
            &cam,
            |g, inst| {
                let d = noisy_depth(g, inst, &cam, &gaussian(sigma, exponent), 3).unwrap();
                let r: Vec<f64> = d.iter().map(|&x| x as f64 - z).collect();
                let (m, sd) = moments(&r);
                assert!(m.abs() < 0.05 * expect, "z {z}: mean {m}");
                assert!(
                    (sd / expect - 1.0).abs() < 0.1,
                    "z {z}: sd {sd} vs {expect}"
                );
            },
        );
    }
}

#[test]
fn grazing_dropout_removes_only_pixels_beyond_the_threshold() {
    // A plane tilted 60 degrees about x under an overhead camera: view angles span about
    // 40-80 degrees across the image.
    let tilt = Affine3A::from_quat(Quat::from_rotation_x(60f32.to_radians()));
    let cam = camera(96, 72, 80.0, DVec3::new(0.0, 0.0, 800.0), DVec3::ZERO);
    let sensor = DepthSensor {
        grazing_dropout_deg: 60.0,
        ..Default::default()
    };
    with_scene(&[plane_mesh(3000.0)], &[(0, tilt)], &cam, |g, inst| {
        let d = noisy_depth(g, inst, &cam, &sensor, 1).unwrap();
        let n = (tilt.transform_vector3(Vec3::Z)).as_dvec3();
        let c2w = cam.world_to_camera.inverse();
        let (mut kept, mut dropped) = (0, 0);
        for v in 0..g.height {
            for u in 0..g.width {
                let i = g.index(u, v);
                let ray = (c2w.r * cam.intrinsics.ray_direction(u as f64, v as f64)).normalize();
                let angle = ray.dot(n).abs().acos().to_degrees();
                if angle > 60.2 {
                    dropped += 1;
                    assert_eq!(d[i], 0.0, "pixel ({u},{v}) at {angle} deg kept");
                } else if angle < 59.8 {
                    kept += 1;
                    assert_eq!(
                        d[i], g.depth_mm[i],
                        "pixel ({u},{v}) at {angle} deg changed"
                    );
                }
            }
        }
        assert!(
            kept > 1000 && dropped > 1000,
            "{kept} kept, {dropped} dropped"
        );
    });
}

#[test]
fn edge_dropout_removes_pixels_at_depth_jumps() {
    let (meshes, placed, cam) = box_on_plane();
    let sensor = DepthSensor {
        edge_dropout_mm: 20.0,
        ..Default::default()
    };
    with_scene(&meshes, &placed, &cam, |g, inst| {
        let d = noisy_depth(g, inst, &cam, &sensor, 1).unwrap();
        let mut dropped = 0;
        for v in 1..g.height - 1 {
            for u in 1..g.width - 1 {
                let i = g.index(u, v);
                let window: Vec<f32> = (0..9)
                    .map(|k| g.depth_mm[g.index(u + k % 3 - 1, v + k / 3 - 1)])
                    .collect();
                let lo = window.iter().cloned().fold(f32::INFINITY, f32::min);
                let hi = window.iter().cloned().fold(0.0, f32::max);
                if hi - lo > 20.0 {
                    dropped += 1;
                    assert_eq!(d[i], 0.0, "edge pixel ({u},{v}) kept");
                } else {
                    assert_eq!(d[i], g.depth_mm[i], "smooth pixel ({u},{v}) changed");
                }
            }
        }
        assert!(dropped > 100, "{dropped} edge pixels");
    });
}

#[test]
fn range_random_dropout_and_quantisation() {
    let cam = overhead(1500.0);
    with_scene(
        &[plane_mesh(3000.0)],
        &[(0, Affine3A::IDENTITY)],
        &cam,
        |g, inst| {
            let far = DepthSensor {
                range_mm: Some(Range::new(200.0, 1400.0)),
                ..Default::default()
            };
            assert!(
                noisy_depth(g, inst, &cam, &far, 1)
                    .unwrap()
                    .iter()
                    .all(|&z| z == 0.0)
            );
            let random = DepthSensor {
                dropout_probability: 0.3,
                ..Default::default()
            };
            let d = noisy_depth(g, inst, &cam, &random, 1).unwrap();
            let missing = d.iter().filter(|&&z| z == 0.0).count() as f64 / d.len() as f64;
            assert!((missing - 0.3).abs() < 0.02, "{missing} missing");
            let steps = DepthSensor {
                quantisation_mm: 2.5,
                ..gaussian(3.0, 1.0)
            };
            let d = noisy_depth(g, inst, &cam, &steps, 1).unwrap();
            assert!(
                d.iter()
                    .all(|&z| (z / 2.5 - (z / 2.5).round()).abs() < 1e-4)
            );
            let distinct: std::collections::BTreeSet<u32> = d.iter().map(|z| z.to_bits()).collect();
            assert!(distinct.len() > 4, "noise lost in quantisation");
        },
    );
}

#[test]
fn kinect_depth_lies_on_the_disparity_lattice() {
    let cam = overhead(1000.0);
    let kinect = DepthSensor {
        noise: DepthNoiseModel::Kinect,
        sigma_at_1m_mm: 1.9,
        sigma_z_exponent: 2.0,
        ..Default::default()
    };
    with_scene(
        &[plane_mesh(3000.0)],
        &[(0, Affine3A::IDENTITY)],
        &cam,
        |g, inst| {
            let d = noisy_depth(g, inst, &cam, &kinect, 1).unwrap();
            let fb = cam.intrinsics.fx * 75.0;
            for &z in &d {
                let steps = fb / z as f64 * 8.0;
                assert!(
                    (steps - steps.round()).abs() < 1e-3,
                    "{z} mm off the lattice"
                );
            }
        },
    );
}

#[test]
fn depth_noise_is_deterministic_for_any_thread_count() {
    let (meshes, placed, cam) = box_on_plane();
    let sensor = DepthSensor {
        lateral_sigma_px: 0.5,
        dropout_probability: 0.05,
        ..gaussian(2.0, 1.0)
    };
    let run = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            with_scene(&meshes, &placed, &cam, |g, inst| {
                noisy_depth(g, inst, &cam, &sensor, seed).unwrap()
            })
        })
    };
    let a = run(1, 5);
    assert_eq!(a, run(2, 5));
    assert_ne!(a, run(2, 6));
}

#[test]
fn rgb_noise_matches_shot_and_read_noise() {
    let (w, h) = (128u32, 96u32);
    let grey = vec![Vec3::splat(0.5); (w * h) as usize];
    let s = RgbSensor {
        shot_noise: 0.01,
        read_noise: 0.02,
        ..Default::default()
    };
    let expect = (0.01f64 * 0.5 + 0.02 * 0.02).sqrt();
    let out = noisy_rgb(&grey, w, h, &s, 9).unwrap();
    for c in 0..3 {
        let r: Vec<f64> = out.iter().map(|p| p[c] as f64 - 0.5).collect();
        let (m, sd) = moments(&r);
        assert!(m.abs() < 0.05 * expect, "channel {c}: mean {m}");
        assert!(
            (sd / expect - 1.0).abs() < 0.1,
            "channel {c}: sd {sd} vs {expect}"
        );
    }
    assert_eq!(out, noisy_rgb(&grey, w, h, &s, 9).unwrap());
    assert_ne!(out, noisy_rgb(&grey, w, h, &s, 10).unwrap());
}

#[test]
fn exposure_white_balance_and_blur() {
    let (w, h) = (32u32, 24u32);
    let grey = vec![Vec3::splat(0.25); (w * h) as usize];
    let gains = RgbSensor {
        exposure_jitter_stops: 0.5,
        white_balance_jitter: 0.1,
        ..Default::default()
    };
    let out = noisy_rgb(&grey, w, h, &gains, 2).unwrap();
    // One gain per channel for the whole image, within 2^±0.5 (1 ± 0.1).
    let g = out[0] / 0.25;
    assert!(
        out.iter()
            .all(|p| (*p / 0.25 - g).abs().max_element() < 1e-5)
    );
    let (lo, hi) = (0.5f32.sqrt() * 0.9, 2f32.sqrt() * 1.1);
    assert!(g.min_element() >= lo && g.max_element() <= hi, "{g}");
    assert!(g.x != g.y || g.y != g.z, "white balance had no effect");

    let mut dot = vec![Vec3::ZERO; (w * h) as usize];
    dot[(12 * w + 16) as usize] = Vec3::ONE;
    let blur = RgbSensor {
        blur_sigma_px: Range::fixed(1.0),
        ..Default::default()
    };
    let out = noisy_rgb(&dot, w, h, &blur, 2).unwrap();
    let total: f32 = out.iter().map(|p| p.x).sum();
    let peak = out[(12 * w + 16) as usize].x;
    // A unit-sigma Gaussian keeps 1 / (2 pi) of a point at its centre.
    assert!(
        (total - 1.0).abs() < 1e-4,
        "blur changed the energy: {total}"
    );
    assert!((peak - 0.159).abs() < 0.01, "peak {peak}");
    assert!(out[(12 * w + 17) as usize].x > 0.05);
}

#[test]
fn bad_parameters_are_errors() {
    let cam = overhead(1000.0);
    with_scene(
        &[plane_mesh(3000.0)],
        &[(0, Affine3A::IDENTITY)],
        &cam,
        |g, inst| {
            let bad = DepthSensor {
                dropout_probability: 1.5,
                ..Default::default()
            };
            let err = noisy_depth(g, inst, &cam, &bad, 0).unwrap_err();
            assert!(err.to_string().contains("dropout_probability"), "{err}");
            let other = overhead(1000.0);
            let mut small = other;
            small.intrinsics.width = 10;
            assert!(noisy_depth(g, inst, &small, &gaussian(1.0, 1.0), 0).is_err());
        },
    );
    let s = RgbSensor {
        read_noise: f64::NAN,
        ..Default::default()
    };
    assert!(noisy_rgb(&[Vec3::ZERO; 4], 2, 2, &s, 0).is_err());
    assert!(noisy_rgb(&[Vec3::ZERO; 3], 2, 2, &RgbSensor::default(), 0).is_err());
}
