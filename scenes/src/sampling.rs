//! Seeded point sampling on meshes: uniform over the surface (area-weighted) and random
//! vertex subsets (DenseFusion draws its model points from the vertices).
//!
//! Every function draws from one `ChaCha8Rng` seeded with the caller's seed, sequentially,
//! so the result depends on the seed and the mesh only, never on the thread count.
//! Lengths are in the mesh's unit (millimetres for catalogue models).

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::mesh::Mesh;

/// One point drawn on a mesh surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceSample {
    /// Position, in the mesh's unit.
    pub point: Vec3,
    /// Unit geometric normal of the triangle it lies on (right-hand rule).
    pub normal: Vec3,
    /// Index into [`Mesh::triangles`].
    pub triangle: usize,
    /// Barycentric weight of the triangle's vertex 1 (as in [`Mesh::color_at`]).
    pub u: f32,
    /// Barycentric weight of the triangle's vertex 2.
    pub v: f32,
}

/// The three corners of triangle `t`, or `None` when an index is past the vertex list (an
/// unvalidated mesh: such triangles get no samples instead of a panic).
fn corners(mesh: &Mesh, t: &[u32; 3]) -> Option<[Vec3; 3]> {
    let p = |i: u32| mesh.positions.get(i as usize).copied();
    Some([p(t[0])?, p(t[1])?, p(t[2])?])
}

/// `n` points uniformly distributed over the surface (probability proportional to area),
/// with the triangle and barycentrics of each. Empty when `n == 0` or the mesh has no area.
pub fn sample_surface(mesh: &Mesh, n: usize, seed: u64) -> Vec<SurfaceSample> {
    // Cumulative areas in f64: summing ~100k f32 areas in f32 would skew the last triangles.
    let mut cumulative = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0f64;
    for t in &mesh.triangles {
        let area = corners(mesh, t)
            .map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length() as f64)
            .filter(|a| a.is_finite())
            .unwrap_or(0.0);
        total += area;
        cumulative.push(total);
    }
    if n == 0 || total.is_nan() || total <= 0.0 {
        return Vec::new();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let r = rng.random::<f64>() * total;
        // The first triangle whose cumulative area exceeds r: zero-area triangles share their
        // predecessor's value and so are never chosen.
        let tri = cumulative
            .partition_point(|&c| c <= r)
            .min(cumulative.len() - 1);
        let (r1, r2) = (rng.random::<f32>(), rng.random::<f32>());
        let Some([a, b, c]) = corners(mesh, &mesh.triangles[tri]) else {
            continue;
        };
        // sqrt(r1) makes the density uniform over the triangle (Osada et al. 2002).
        let s = r1.sqrt();
        let (u, v) = (s * (1.0 - r2), s * r2);
        let point = a * (1.0 - s) + b * u + c * v;
        let normal = (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Z);
        out.push(SurfaceSample {
            point,
            normal,
            triangle: tri,
            u,
            v,
        });
    }
    out
}

/// `n` points uniformly distributed over the surface; see [`sample_surface`].
pub fn sample_surface_points(mesh: &Mesh, n: usize, seed: u64) -> Vec<Vec3> {
    sample_surface(mesh, n, seed)
        .into_iter()
        .map(|s| s.point)
        .collect()
}

/// Indices of a random subset of `n` distinct vertices, in increasing order (DenseFusion
/// deletes a random set of vertices and keeps the rest in file order). All vertices when
/// `n >= positions.len()`.
pub fn sample_vertex_indices(mesh: &Mesh, n: usize, seed: u64) -> Vec<usize> {
    let len = mesh.positions.len();
    if n >= len {
        return (0..len).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut idx = rand::seq::index::sample(&mut rng, len, n).into_vec();
    idx.sort_unstable();
    idx
}

/// The positions of a random subset of `n` distinct vertices; see [`sample_vertex_indices`].
pub fn sample_vertices(mesh: &Mesh, n: usize, seed: u64) -> Vec<Vec3> {
    sample_vertex_indices(mesh, n, seed)
        .into_iter()
        .map(|i| mesh.positions[i])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two triangles in the z = 0 plane with areas 1 (x < 0) and 3 (x > 0).
    fn one_to_three() -> Mesh {
        Mesh {
            positions: vec![
                Vec3::new(-2.0, 0.0, 0.0),
                Vec3::new(-1.0, 0.0, 0.0),
                Vec3::new(-1.0, 2.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(4.0, 0.0, 0.0),
                Vec3::new(4.0, 2.0, 0.0),
            ],
            triangles: vec![[0, 1, 2], [3, 4, 5]],
            ..Default::default()
        }
    }

    #[test]
    fn same_seed_same_points_other_seed_other_points() {
        let m = one_to_three();
        let a = sample_surface_points(&m, 100, 7);
        assert_eq!(a.len(), 100);
        assert_eq!(a, sample_surface_points(&m, 100, 7));
        assert_ne!(a, sample_surface_points(&m, 100, 8));
        let v = sample_vertices(&m, 3, 1);
        assert_eq!(v, sample_vertices(&m, 3, 1));
    }

    #[test]
    fn points_split_by_area_and_lie_on_the_triangles() {
        let m = one_to_three();
        let n = 40_000;
        let pts = sample_surface(&m, n, 3);
        let left = pts.iter().filter(|s| s.point.x < 0.0).count();
        // Expected 1/4 of the points; 5 standard deviations of a binomial is ~0.011 n.
        let frac = left as f64 / n as f64;
        assert!((frac - 0.25).abs() < 0.011, "left fraction {frac}");
        for s in &pts {
            let [a, b, c] = m.triangles[s.triangle].map(|i| m.positions[i as usize]);
            assert!(s.u >= 0.0 && s.v >= 0.0 && s.u + s.v <= 1.0 + 1e-6);
            let back = a * (1.0 - s.u - s.v) + b * s.u + c * s.v;
            assert!((back - s.point).length() < 1e-5);
            assert_eq!(s.point.z, 0.0);
            assert_eq!(s.normal, Vec3::Z);
        }
        // Uniform within a triangle: the left triangle's part below y = 1 (its base is on
        // y = 0, its apex at y = 2) holds 3/4 of its area.
        let low = pts
            .iter()
            .filter(|s| s.triangle == 0 && s.point.y < 1.0)
            .count();
        let frac = low as f64 / left as f64;
        assert!((frac - 0.75).abs() < 0.025, "low fraction {frac}");
    }

    #[test]
    fn degenerate_input_gives_no_points_instead_of_panicking() {
        let mut m = one_to_three();
        assert!(sample_surface_points(&m, 0, 1).is_empty());
        m.triangles = vec![[0, 1, 99]];
        assert!(sample_surface_points(&m, 10, 1).is_empty());
        m.triangles.clear();
        assert!(sample_surface_points(&m, 10, 1).is_empty());
    }

    #[test]
    fn vertex_subset_is_sorted_distinct_and_capped() {
        let m = Mesh {
            positions: (0..50).map(|i| Vec3::splat(i as f32)).collect(),
            ..Default::default()
        };
        let idx = sample_vertex_indices(&m, 20, 5);
        assert_eq!(idx.len(), 20);
        assert!(idx.windows(2).all(|w| w[0] < w[1]));
        assert_ne!(idx, sample_vertex_indices(&m, 20, 6));
        assert_eq!(
            sample_vertex_indices(&m, 80, 5),
            (0..50).collect::<Vec<_>>()
        );
    }
}
