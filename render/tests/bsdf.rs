//! The physically based surface model against independent integrals: the GGX distribution and
//! its visible normals are normalised, the samplers draw what their densities say, a white
//! conductor reflects at most all the light and nearly all of it when smooth (a furnace), its
//! albedo at every roughness equals a quadrature of the lobe that shares no code path with the
//! sampler, Lambert reflects its albedo, and the glTF model is reciprocal and conserves energy
//! but at grazing views (where the specification's Fresnel mix gains some).

use std::f32::consts::PI;
use std::f64::consts::PI as PI64;

use glam::Vec3;
use pam_render::pbr::microfacet::Ggx;
use pam_render::pbr::principled::{Lambert, MetallicRoughness};

mod common;
use common::kronecker;

/// A direction at polar angle `theta` (radians) in the xz-plane.
fn dir(theta: f32) -> Vec3 {
    Vec3::new(theta.sin(), 0.0, theta.cos())
}

/// `∫ g(h) D(h) h.z dω_h` over the upper hemisphere by the midpoint rule in the variables
/// that make `D h.z dω` uniform: `tan θ = alpha sqrt(ξ / (1 - ξ))`, `φ` uniform.
fn over_ndf(alpha: f32, n: usize, mut g: impl FnMut(Vec3) -> f64) -> f64 {
    let (nx, np) = (n, n / 2);
    let mut sum = 0.0;
    for i in 0..nx {
        let xi = (i as f64 + 0.5) / nx as f64;
        let theta = (alpha as f64 * (xi / (1.0 - xi)).sqrt()).atan();
        for j in 0..np {
            let phi = 2.0 * PI64 * (j as f64 + 0.5) / np as f64;
            let h = Vec3::new(
                (theta.sin() * phi.cos()) as f32,
                (theta.sin() * phi.sin()) as f32,
                theta.cos() as f32,
            );
            sum += g(h);
        }
    }
    sum / (nx * np) as f64
}

/// `∫ g(w) dω` over the upper hemisphere by the midpoint rule in `(cos θ, φ)`.
fn over_hemisphere(n: usize, mut g: impl FnMut(Vec3) -> f64) -> f64 {
    let mut sum = 0.0;
    for i in 0..n {
        let mu = (i as f64 + 0.5) / n as f64;
        let s = (1.0 - mu * mu).sqrt();
        for j in 0..2 * n {
            let phi = PI64 * (j as f64 + 0.5) / n as f64;
            sum += g(Vec3::new(
                (s * phi.cos()) as f32,
                (s * phi.sin()) as f32,
                mu as f32,
            ));
        }
    }
    sum * 2.0 * PI64 / (2 * n * n) as f64
}

/// `∫ g(w) dω` over the upper hemisphere by the midpoint rule in `(θ, φ)`.
fn over_theta(n: usize, mut g: impl FnMut(Vec3) -> f64) -> f64 {
    let (dt, dp) = (0.5 * PI64 / n as f64, PI64 / n as f64);
    let mut sum = 0.0;
    for i in 0..n {
        let theta = (i as f64 + 0.5) * dt;
        let (st, ct) = theta.sin_cos();
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) * dp;
            let w = Vec3::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
            sum += g(w) * st;
        }
    }
    sum * dt * dp
}

#[test]
fn the_ndf_and_the_visible_normals_are_normalised() {
    for alpha in [0.05f32, 0.2, 0.5, 1.0] {
        let ggx = Ggx::new(alpha);
        // ∫ D(h) h.z dω in (cos θ, φ): independent of the substitution above.
        let n = 400_000;
        let mut total = 0.0f64;
        for i in 0..n {
            let mu = (i as f64 + 0.5) / n as f64;
            let h = Vec3::new((1.0 - mu * mu).sqrt() as f32, 0.0, mu as f32);
            total += ggx.d(h) as f64 * mu;
        }
        let total = total * 2.0 * PI64 / n as f64;
        assert!(
            (total - 1.0).abs() < 2e-3,
            "alpha {alpha}: ∫ D cos = {total}"
        );
        for theta in [0.0f32, 0.6, 1.2, 1.5] {
            let wo = dir(theta);
            // ∫ D_wo(h) dω in (θ, φ), uniform in θ so that the narrow peak at the normal and
            // the grazing edge are both resolved.
            let v = over_theta(1000, |h| ggx.visible_d(wo, h) as f64);
            assert!(
                (v - 1.0).abs() < 3e-3,
                "alpha {alpha}, θ {theta}: ∫ D_wo = {v}"
            );
        }
    }
}

#[test]
fn sampled_directions_follow_the_reported_density() {
    // With a diffuse part the mixture covers the hemisphere, so E[g(wi) / pdf(wi)] = ∫ g dω
    // holds for any g exactly when the sampler draws from `pdf`.
    let g = |w: Vec3| (w.z as f64).powi(2) + 0.5 * (w.x as f64 + 1.0);
    let exact = over_hemisphere(600, g);
    for (roughness, metallic) in [(0.2f32, 0.0f32), (0.5, 0.5), (0.9, 0.0), (0.05, 0.3)] {
        let m = MetallicRoughness {
            base_colour: Vec3::new(0.8, 0.5, 0.3),
            metallic,
            roughness,
            specular: 0.5,
        };
        for theta in [0.1f32, 0.8, 1.3] {
            let wo = dir(theta);
            let n = 400_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for [a, b, c] in kronecker::<3>(n) {
                if let Some(s) = m.sample(wo, a, [b, c]) {
                    assert!((s.pdf - m.pdf(wo, s.wi)).abs() <= 1e-4 * s.pdf.max(1.0));
                    let x = g(s.wi) / s.pdf as f64;
                    sum += x;
                    sum2 += x * x;
                }
            }
            let mean = sum / n as f64;
            let sigma = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - exact).abs() < 4.0 * sigma + 2e-3 * exact,
                "roughness {roughness}, metallic {metallic}, θ {theta}: {mean} vs {exact} (σ {sigma})"
            );
        }
    }
}

#[test]
fn a_white_conductor_is_a_furnace() {
    // F0 = 1: every facet reflects everything, so the albedo is what masking leaves.
    for roughness in [0.05f32, 0.1, 0.3, 0.5, 0.7, 1.0] {
        let m = MetallicRoughness {
            base_colour: Vec3::ONE,
            metallic: 1.0,
            roughness,
            specular: 0.5,
        };
        let ggx = m.ggx();
        for theta in [0.0f32, 0.5, 1.0, 1.3] {
            let wo = dir(theta);
            // The lobe's directional albedo, ∫ f cos dω_i, integrated over facet normals:
            // dω_i = 4 |wo.h| dω_h, so ∫ D G2 / (4 wo.z) · 4 (wo.h) / h.z (D h.z dω_h) / D.
            let quadrature = over_ndf(ggx.alpha(), 1200, |h| {
                let wi = 2.0 * wo.dot(h) * h - wo;
                if wi.z <= 0.0 || wo.dot(h) <= 0.0 {
                    return 0.0;
                }
                (ggx.g2(wo, wi) * wo.dot(h) / (wo.z * h.z)) as f64
            });
            assert!(
                quadrature <= 1.0 + 1e-3,
                "r {roughness} θ {theta}: {quadrature}"
            );
            if roughness <= 0.1 && theta <= 1.0 {
                assert!(quadrature > 0.99, "r {roughness} θ {theta}: {quadrature}");
            }
            // The same albedo from the sampler's weights.
            let n = 200_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for [a, b, c] in kronecker::<3>(n) {
                if let Some(s) = m.sample(wo, a, [b, c]) {
                    let w = s.weight.x as f64;
                    assert!((s.weight - Vec3::splat(s.weight.x)).abs().max_element() < 1e-5);
                    sum += w;
                    sum2 += w * w;
                }
            }
            let mean = sum / n as f64;
            let sigma = ((sum2 / n as f64 - mean * mean) / n as f64).sqrt();
            assert!(
                (mean - quadrature).abs() < 4.0 * sigma + 2e-3,
                "r {roughness} θ {theta}: sampled {mean}, quadrature {quadrature}"
            );
        }
    }
}

#[test]
fn lambert_reflects_its_albedo() {
    let l = Lambert {
        albedo: Vec3::new(0.7, 0.4, 0.1),
    };
    let wo = dir(0.7);
    let a = over_hemisphere(400, |wi| (l.eval(wo, wi).x * wi.z) as f64);
    assert!((a - 0.7).abs() < 1e-4, "{a}");
    for [_, b, c] in kronecker::<3>(1000) {
        let s = l.sample(wo, [b, c]).unwrap();
        assert_eq!(s.weight, l.albedo);
        assert!((s.pdf - s.wi.z / PI).abs() < 1e-6);
    }
}

#[test]
fn the_gltf_model_is_reciprocal_and_conserves_energy_but_at_grazing_views() {
    for (roughness, metallic) in [(0.3f32, 0.0f32), (0.6, 0.4), (1.0, 0.0)] {
        let m = MetallicRoughness {
            base_colour: Vec3::ONE,
            metallic,
            roughness,
            specular: 0.5,
        };
        for [a, b, c] in kronecker::<3>(2000) {
            let wo = Vec3::new(a - 0.5, b - 0.5, c + 0.05).normalize();
            let wi = Vec3::new(b - 0.5, c - 0.5, a + 0.05).normalize();
            let (x, y) = (m.eval(wo, wi), m.eval(wi, wo));
            assert!((x - y).abs().max_element() <= 1e-5 * x.max_element().max(1.0));
        }
        for theta in [0.0f32, 0.7, 1.3] {
            let wo = dir(theta);
            // The diffuse part is smooth over wi; the specular part is integrated over normals.
            let ggx = m.ggx();
            let diffuse = over_hemisphere(300, |wi| {
                let h = (wo + wi).normalize();
                let f = m.fresnel(wo.dot(h));
                (((Vec3::ONE - f) * (1.0 - metallic) / PI).x * wi.z) as f64
            });
            let specular = over_ndf(ggx.alpha(), 800, |h| {
                let wi = 2.0 * wo.dot(h) * h - wo;
                if wi.z <= 0.0 || wo.dot(h) <= 0.0 {
                    return 0.0;
                }
                let f = m.fresnel(wo.dot(h)).x;
                (f * ggx.g2(wo, wi) * wo.dot(h) / (wo.z * h.z)) as f64
            });
            let total = diffuse + specular;
            // glTF's mix weighs the diffuse lobe by 1 - F at each half vector, not by what the
            // specular lobe took from that view: at grazing views the sum exceeds 1 (by 14 %
            // at 74 degrees for a white dielectric of roughness 0.3), as the specification's
            // model does.
            let bound = if theta <= 0.7 { 1.0 + 2e-3 } else { 1.2 };
            assert!(
                total <= bound,
                "r {roughness} m {metallic} θ {theta}: {total}"
            );
            assert!(total > 0.5, "r {roughness} m {metallic} θ {theta}: {total}");
        }
    }
}
