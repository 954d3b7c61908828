//! `stable` placement: rejection sampling of a resting pose (`resting`), a yaw and a position
//! per object, with no physics.

use std::f64::consts::PI;

use glam::{DMat3, DVec3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::Pose;
use scenes::preset::SceneSetup;

use super::hulls::{ModelHull, overlap, z_extent};
use super::{uniform, world_com};

/// A resting rotation of `hull` drawn by probability (or upright), then a yaw.
fn draw_rotation(hull: &ModelHull, upright: bool, rng: &mut ChaCha8Rng) -> DMat3 {
    let rest = if upright {
        DMat3::IDENTITY
    } else {
        let mut u = rng.random::<f64>();
        let mut chosen = hull.stable[hull.stable.len() - 1].rotation;
        for p in &hull.stable {
            if u < p.probability {
                chosen = p.rotation;
                break;
            }
            u -= p.probability;
        }
        chosen
    };
    DMat3::from_rotation_z(rng.random_range(-PI..PI)) * rest
}

/// A model pose with rotation `r` whose centre of mass is above `(x, y)` and whose lowest point
/// lies on z = `floor`.
pub(crate) fn pose_at(hull: &ModelHull, r: DMat3, x: f64, y: f64, floor: f64) -> Pose {
    let com = r * hull.centre_of_mass;
    let pose = Pose::new(r, DVec3::new(x - com.x, y - com.y, 0.0));
    let (lo, _) = z_extent(hull, &pose);
    Pose::new(r, pose.t_mm + DVec3::Z * (floor - lo))
}

/// Places `models` (library indices) one after another; an object that finds no free spot in
/// `max_tries` is left out. Returns (model, model-to-world pose) in the order placed.
pub fn place_stable(
    scene: &SceneSetup,
    hulls: &[ModelHull],
    models: &[usize],
    rng: &mut ChaCha8Rng,
) -> Vec<(usize, Pose)> {
    let [ax, ay] = scene.placement_area_mm.map(|a| a.abs() / 2.0);
    let [sx, sy] = scene.support_size_mm.map(|a| a.abs() / 2.0);
    let near = scene.neighbour_distance_mm;
    let mut placed: Vec<(usize, Pose)> = Vec::new();
    for &m in models {
        let hull = &hulls[m];
        for _ in 0..scene.max_tries.max(1) {
            let r = draw_rotation(hull, scene.upright, rng);
            let (x, y) = (uniform_sym(rng, ax), uniform_sym(rng, ay));
            let pose = pose_at(hull, r, x, y, 0.0);
            if !inside_support(hull, &pose, sx, sy) {
                continue;
            }
            let c = world_com(&pose, hull);
            let nearest = placed
                .iter()
                .map(|(o, p)| world_com(p, &hulls[*o]).distance(c))
                .fold(f64::INFINITY, f64::min);
            if !placed.is_empty() && !(near.min..=near.max).contains(&nearest) {
                continue;
            }
            if placed
                .iter()
                .any(|(o, p)| overlap(hull, &pose, &hulls[*o], p))
            {
                continue;
            }
            placed.push((m, pose));
            break;
        }
    }
    placed
}

/// Uniform in `[-half, half]`.
pub(crate) fn uniform_sym(rng: &mut ChaCha8Rng, half: f64) -> f64 {
    uniform(rng, scenes::preset::Range::new(-half, half))
}

/// Whether every hull vertex lies over the support rectangle `[-sx, sx] x [-sy, sy]`.
pub(crate) fn inside_support(hull: &ModelHull, pose: &Pose, sx: f64, sy: f64) -> bool {
    hull.vertices.iter().all(|v| {
        let p = pose.transform_point(v.as_dvec3());
        p.x.abs() <= sx && p.y.abs() <= sy
    })
}
