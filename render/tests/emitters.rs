//! Area and point emitters against closed-form irradiance: a diffuse point under a quad
//! (Lambert's polygon formula) and on the axis of a disc, the densities of sampled points
//! agree with `pdf`, point lights give `I cos θ / d²`, and emitters light one side only.

use std::f64::consts::PI;

use glam::{DVec3, Vec3};
use pam_render::pbr::emitters::Emitter;

mod common;
use common::{kronecker, polygon_irradiance};

/// Irradiance at `at` (surface normal `n`) by sampling the emitter, with the reported
/// densities checked against `pdf` on the way.
fn sampled_irradiance(e: &Emitter, at: Vec3, n: Vec3, count: usize) -> f64 {
    let mut sum = 0.0f64;
    for u in kronecker::<2>(count) {
        let Some(s) = e.sample(at, u) else { continue };
        if !s.is_delta {
            let pdf = e.pdf(at, s.position);
            assert!(
                (pdf - s.pdf).abs() <= 1e-3 * s.pdf,
                "{pdf} against {}",
                s.pdf
            );
        }
        let cos = f64::from(n.dot(s.direction).max(0.0));
        sum += f64::from(s.radiance.x) * cos / f64::from(s.pdf);
    }
    sum / count as f64
}

#[test]
fn a_quad_gives_lamberts_irradiance() {
    let l = 3.0f32;
    let quad = Emitter::Quad {
        corner: Vec3::new(-100.0, -50.0, 400.0),
        edge_u: Vec3::new(0.0, 150.0, 0.0),
        edge_v: Vec3::new(250.0, 0.0, 30.0),
        radiance: Vec3::splat(l),
    };
    let corners = [
        DVec3::new(-100.0, -50.0, 400.0),
        DVec3::new(-100.0, 100.0, 400.0),
        DVec3::new(150.0, 100.0, 430.0),
        DVec3::new(150.0, -50.0, 430.0),
    ];
    for (at, n) in [
        (Vec3::ZERO, Vec3::Z),
        (Vec3::new(200.0, 30.0, 0.0), Vec3::Z),
        (
            Vec3::new(0.0, 0.0, 100.0),
            Vec3::new(0.3, -0.2, 1.0).normalize(),
        ),
    ] {
        let exact = polygon_irradiance(f64::from(l), at.as_dvec3(), n.as_dvec3(), &corners);
        let estimate = sampled_irradiance(&quad, at, n, 100_000);
        assert!(
            (estimate - exact).abs() < 2e-3 * exact,
            "at {at}: sampled {estimate}, Lambert {exact}"
        );
    }
    // The back side is dark.
    assert!(
        quad.sample(Vec3::new(0.0, 0.0, 1000.0), [0.5, 0.5])
            .is_none()
    );
}

#[test]
fn a_disc_on_its_axis_gives_pi_r2_over_h2_plus_r2() {
    let (l, r, h) = (2.0f32, 80.0f32, 300.0f32);
    let disc = Emitter::Disc {
        centre: Vec3::new(0.0, 0.0, h),
        normal: -Vec3::Z,
        radius: r,
        radiance: Vec3::splat(l),
    };
    let exact = f64::from(l) * PI * f64::from(r * r) / f64::from(h * h + r * r);
    let estimate = sampled_irradiance(&disc, Vec3::ZERO, Vec3::Z, 100_000);
    assert!(
        (estimate - exact).abs() < 2e-3 * exact,
        "{estimate} against {exact}"
    );
    assert!((disc.area() - PI as f32 * r * r).abs() < 1e-2);
    assert!(
        disc.sample(Vec3::new(0.0, 0.0, 2.0 * h), [0.3, 0.3])
            .is_none()
    );
}

#[test]
fn a_point_light_gives_intensity_over_distance_squared() {
    let light = Emitter::Point {
        position: Vec3::new(300.0, 0.0, 400.0),
        intensity: Vec3::splat(5.0),
    };
    let s = light.sample(Vec3::ZERO, [0.0, 0.0]).unwrap();
    assert!(s.is_delta && s.pdf == 1.0);
    assert!((s.distance - 500.0).abs() < 1e-3);
    let e = sampled_irradiance(&light, Vec3::ZERO, Vec3::Z, 1);
    assert!((e - 5.0 * 0.8 / 250_000.0).abs() < 1e-9, "{e}");
    assert_eq!(light.pdf(Vec3::ZERO, Vec3::new(300.0, 0.0, 400.0)), 0.0);
}
