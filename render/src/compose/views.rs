//! Camera views on a spherical shell around a point of interest, as BlenderProc's
//! `sampler.shell` plus `rotation_from_forward_vec` with an in-plane rotation.
//!
//! The point of interest is the target closest to the mean of up to `look_at_targets` random
//! targets (BlenderProc's `compute_poi`), jittered in a ball. The camera centre lies at a
//! distance, elevation (above the support plane) and azimuth from it, looks at it, and is
//! rolled about its optical axis. Axes are OpenCV's: x right, y down, z forward.

use glam::{DMat3, DVec3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::Pose;
use scenes::preset::Preset;

use super::hulls::{ModelHull, point_distance};
use super::{uniform, world_com};
use crate::camera::Camera;
use crate::scene::PlacedObject;

/// Views tried before one that violates the clearance is accepted anyway.
pub const CLEARANCE_TRIES: u32 = 10;

/// One view's camera and the point it looks at (world, mm).
pub fn sample_view(
    preset: &Preset,
    hulls: &[ModelHull],
    objects: &[PlacedObject],
    rng: &mut ChaCha8Rng,
) -> (Camera, DVec3) {
    let c = &preset.camera;
    let look_at = point_of_interest(preset, hulls, objects, rng);
    let mut last = None;
    for _ in 0..CLEARANCE_TRIES {
        let distance = uniform(rng, c.distance_mm);
        let elevation = uniform(rng, c.elevation_deg).to_radians();
        let azimuth = uniform(rng, c.azimuth_deg).to_radians();
        let roll = uniform(rng, c.roll_deg).to_radians();
        let eye = look_at
            + distance
                * DVec3::new(
                    elevation.cos() * azimuth.cos(),
                    elevation.cos() * azimuth.sin(),
                    elevation.sin(),
                );
        let camera = Camera::new(preset.intrinsics(), look_at_pose(eye, look_at, roll));
        let clear = objects
            .iter()
            .all(|o| point_distance(&hulls[o.model], &o.pose, eye) >= c.min_clearance_mm);
        last = Some(camera);
        if clear {
            break;
        }
    }
    // CLEARANCE_TRIES > 0, so a camera was made.
    (
        last.unwrap_or_else(|| Camera::new(preset.intrinsics(), Pose::IDENTITY)),
        look_at,
    )
}

/// The world-to-camera pose of a camera at `eye` looking at `target`, rolled by `roll` (rad)
/// about its optical axis; at roll 0 the image's up is the world's +Z.
pub fn look_at_pose(eye: DVec3, target: DVec3, roll: f64) -> Pose {
    let z = (target - eye).normalize_or(DVec3::NEG_Z);
    // Straight down (or up) the world's Z has no horizon: take +Y as the reference up.
    let up = if z.cross(DVec3::Z).length() < 1e-6 {
        DVec3::Y
    } else {
        DVec3::Z
    };
    let x0 = z.cross(up).normalize();
    let y0 = z.cross(x0);
    let (s, c) = roll.sin_cos();
    let x = c * x0 + s * y0;
    let y = z.cross(x);
    let c2w = DMat3::from_cols(x, y, z);
    let w2c = c2w.transpose();
    Pose::new(w2c, -(w2c * eye))
}

/// The target closest to the mean of up to `look_at_targets` random targets, jittered.
fn point_of_interest(
    preset: &Preset,
    hulls: &[ModelHull],
    objects: &[PlacedObject],
    rng: &mut ChaCha8Rng,
) -> DVec3 {
    let mut centres: Vec<DVec3> = objects
        .iter()
        .filter(|o| o.annotated)
        .map(|o| world_com(&o.pose, &hulls[o.model]))
        .collect();
    if centres.is_empty() {
        centres = objects
            .iter()
            .map(|o| world_com(&o.pose, &hulls[o.model]))
            .collect();
    }
    // Partial shuffle: the first n are a random subset.
    let n = (preset.camera.look_at_targets.max(1) as usize).min(centres.len());
    for i in 0..n {
        let j = rng.random_range(i..centres.len());
        centres.swap(i, j);
    }
    let poi = if n == 0 {
        DVec3::ZERO
    } else {
        let mean = centres[..n].iter().sum::<DVec3>() / n as f64;
        centres[..n]
            .iter()
            .copied()
            .min_by(|a, b| a.distance(mean).total_cmp(&b.distance(mean)))
            .unwrap_or(mean)
    };
    poi + preset.camera.look_at_jitter_mm.abs() * in_unit_ball(rng)
}

/// A point uniform in the unit ball (rejection from the cube).
pub(crate) fn in_unit_ball(rng: &mut ChaCha8Rng) -> DVec3 {
    loop {
        let p = DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if p.length_squared() <= 1.0 {
            return p;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn look_at_axes_are_opencv_and_right_handed() {
        let eye = DVec3::new(0.0, -1000.0, 0.0);
        let pose = look_at_pose(eye, DVec3::ZERO, 0.0);
        let r = pose.r;
        // Looking along +Y with +Z up: x right = +X, y down = -Z, z forward = +Y.
        assert!((r.row(0) - DVec3::X).length() < 1e-12);
        assert!((r.row(1) - DVec3::NEG_Z).length() < 1e-12);
        assert!((r.row(2) - DVec3::Y).length() < 1e-12);
        assert!((r.determinant() - 1.0).abs() < 1e-12);
        assert!(pose.transform_point(eye).length() < 1e-9);
        // Straight down is handled, and a quarter roll turns x into y.
        let down = look_at_pose(DVec3::Z * 500.0, DVec3::ZERO, 0.0);
        assert!((down.r.row(2) - DVec3::NEG_Z).length() < 1e-12);
        let rolled = look_at_pose(eye, DVec3::ZERO, std::f64::consts::FRAC_PI_2);
        assert!((rolled.r.row(0) - DVec3::NEG_Z).length() < 1e-12);
    }
}
