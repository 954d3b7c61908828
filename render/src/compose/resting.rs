//! Each model's resting poses on a plane, after trimesh's `compute_stable_poses`
//! (quasi-static drop): the object lands on the hull facet that the direction of gravity from
//! its centre of mass passes through, so a facet's chance is the solid angle it subtends at
//! the centre of mass over 4π. A facet is stable when the centre of mass projects inside it;
//! an unstable facet topples over the edge the projection lies beyond, onto the neighbouring
//! facet, and hands its chance on.

use std::collections::BTreeMap;

use glam::{DMat3, DQuat, DVec3, Vec3};

/// One way a model rests on a plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StablePose {
    /// Model-to-rest rotation: turns the resting facet's outward normal to -Z.
    pub rotation: DMat3,
    /// Chance of landing in this pose when dropped at random; the poses of a model sum to 1.
    pub probability: f64,
}

/// Poses with a smaller chance are dropped: a sliver facet of a scanned mesh is a pose no
/// real drop ends in.
const MIN_PROBABILITY: f64 = 1e-3;

/// The stable poses of the hull (`vertices`, `triangles` counter-clockwise from outside) with
/// centre of mass `com`, most likely first. Empty for a degenerate hull.
pub fn stable_poses(vertices: &[Vec3], triangles: &[[u32; 3]], com: DVec3) -> Vec<StablePose> {
    let v = |i: u32| vertices[i as usize].as_dvec3();
    let normals: Vec<DVec3> = triangles
        .iter()
        .map(|t| {
            (v(t[1]) - v(t[0]))
                .cross(v(t[2]) - v(t[0]))
                .normalize_or_zero()
        })
        .collect();
    // Facets: coplanar triangles (on a convex hull, equal normals mean one plane).
    let mut facet_of = vec![usize::MAX; triangles.len()];
    let mut facet_normals: Vec<DVec3> = Vec::new();
    for (t, n) in normals.iter().enumerate() {
        if *n == DVec3::ZERO {
            continue;
        }
        let f = facet_normals
            .iter()
            .position(|m| m.dot(*n) > 1.0 - 1e-6)
            .unwrap_or_else(|| {
                facet_normals.push(*n);
                facet_normals.len() - 1
            });
        facet_of[t] = f;
    }
    let nf = facet_normals.len();
    if nf < 4 {
        return Vec::new();
    }
    let mut chance = vec![0.0f64; nf];
    for (t, tri) in triangles.iter().enumerate() {
        if facet_of[t] != usize::MAX {
            chance[facet_of[t]] += solid_angle(v(tri[0]) - com, v(tri[1]) - com, v(tri[2]) - com);
        }
    }
    // Directed edge -> triangle, to find the facet across an edge.
    let mut edge_tri: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for (t, tri) in triangles.iter().enumerate() {
        for k in 0..3 {
            edge_tri.insert((tri[k], tri[(k + 1) % 3]), t);
        }
    }
    // Where each facet topples to (itself when stable, None when its neighbour is unknown).
    let mut next: Vec<Option<usize>> = vec![None; nf];
    for (f, n) in facet_normals.iter().enumerate() {
        let a = triangles
            .iter()
            .zip(&facet_of)
            .find(|(_, ff)| **ff == f)
            .map(|(t, _)| v(t[0]))
            .unwrap_or_default();
        let p = com - n.dot(com - a) * *n;
        // The boundary edge the projection lies farthest beyond (negative: inside them all).
        let mut worst: Option<(f64, usize)> = None;
        for (t, tri) in triangles.iter().enumerate() {
            if facet_of[t] != f {
                continue;
            }
            for k in 0..3 {
                let (i, j) = (tri[k], tri[(k + 1) % 3]);
                let across = edge_tri.get(&(j, i)).map(|&o| facet_of[o]);
                if across == Some(f) {
                    continue;
                }
                let inward = n.cross(v(j) - v(i)).normalize_or_zero();
                let beyond = -(p - v(i)).dot(inward);
                if worst.is_none_or(|(b, _)| beyond > b) {
                    worst = across.filter(|&o| o != usize::MAX).map(|o| (beyond, o));
                }
            }
        }
        next[f] = match worst {
            Some((beyond, _)) if beyond <= 0.0 => Some(f),
            Some((_, o)) => Some(o),
            None => Some(f),
        };
    }
    let mut sink = vec![0.0f64; nf];
    for (f, &c) in chance.iter().enumerate() {
        let mut at = f;
        // Toppling lowers the centre of mass, so chains end; the cap only guards round-off.
        for _ in 0..nf {
            match next[at] {
                Some(n) if n == at => {
                    sink[at] += c;
                    break;
                }
                Some(n) => at = n,
                None => break,
            }
        }
    }
    let total: f64 = sink.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut poses: Vec<StablePose> = (0..nf)
        .filter(|&f| sink[f] / total >= MIN_PROBABILITY)
        .map(|f| StablePose {
            rotation: DMat3::from_quat(DQuat::from_rotation_arc(facet_normals[f], DVec3::NEG_Z)),
            probability: sink[f] / total,
        })
        .collect();
    let kept: f64 = poses.iter().map(|p| p.probability).sum();
    for p in &mut poses {
        p.probability /= kept;
    }
    // Stable sort: ties keep facet order, so the list is deterministic.
    poses.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    poses
}

/// The solid angle of triangle (a, b, c) seen from the origin (Van Oosterom and Strackee).
fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c)).abs();
    let den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * num.atan2(den)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn box_hull(h: Vec3) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let pts: Vec<Vec3> = (0..8)
            .map(|i| {
                Vec3::new(
                    if i & 1 == 0 { -h.x } else { h.x },
                    if i & 2 == 0 { -h.y } else { h.y },
                    if i & 4 == 0 { -h.z } else { h.z },
                )
            })
            .collect();
        let input: Vec<_> = pts
            .iter()
            .map(|p| rapier3d::parry::math::Vector::from_array(p.to_array()))
            .collect();
        let (v, t) = rapier3d::parry::transformation::convex_hull(&input);
        (
            v.iter().map(|p| Vec3::from_array(p.to_array())).collect(),
            t,
        )
    }

    #[test]
    fn a_box_rests_on_its_six_faces_the_big_ones_most() {
        let (v, t) = box_hull(Vec3::new(10.0, 20.0, 40.0));
        let poses = stable_poses(&v, &t, DVec3::ZERO);
        assert_eq!(poses.len(), 6);
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-9);
        // The two largest faces (20 x 40 mm... normal along x) come first.
        let down = poses[0].rotation * DVec3::X;
        assert!(down.z.abs() > 0.999, "{down}");
        assert!(poses[0].probability > poses[5].probability * 2.0);
    }

    #[test]
    fn a_leaning_block_topples_off_its_top_and_bottom() {
        // A sheared block: the top is shifted 30 mm along x, so the centre of mass (x = 15)
        // projects outside both the bottom (x in -10..10) and the top (x in 20..40).
        let mut pts = Vec::new();
        for i in 0..8 {
            let z = if i & 4 == 0 { -10.0 } else { 10.0 };
            let x = if i & 1 == 0 { -10.0 } else { 10.0 } + if z > 0.0 { 30.0 } else { 0.0 };
            pts.push(Vec3::new(x, if i & 2 == 0 { -10.0 } else { 10.0 }, z));
        }
        let input: Vec<_> = pts
            .iter()
            .map(|p| rapier3d::parry::math::Vector::from_array(p.to_array()))
            .collect();
        let (v, t) = rapier3d::parry::transformation::convex_hull(&input);
        let v: Vec<Vec3> = v.iter().map(|p| Vec3::from_array(p.to_array())).collect();
        let poses = stable_poses(&v, &t, DVec3::new(15.0, 0.0, 0.0));
        assert!(!poses.is_empty() && poses.len() <= 4, "{poses:?}");
        for p in &poses {
            let normal = p.rotation.transpose() * DVec3::NEG_Z;
            assert!(normal.z.abs() < 0.99, "rests on top or bottom: {normal}");
        }
        let sum: f64 = poses.iter().map(|p| p.probability).sum();
        assert!((sum - 1.0).abs() < 1e-9);
    }
}
