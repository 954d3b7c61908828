//! Hand-built meshes and cameras shared by the render tests.
#![allow(dead_code)]

use glam::{DMat3, DVec3, Vec3};
use scenes::{Mesh, Pose};

/// An axis-aligned box mesh centred at the origin with half-extents `h` (mm).
pub fn box_mesh(h: Vec3) -> Mesh {
    let mut positions = Vec::new();
    for i in 0..8 {
        positions.push(Vec3::new(
            if i & 1 == 0 { -h.x } else { h.x },
            if i & 2 == 0 { -h.y } else { h.y },
            if i & 4 == 0 { -h.z } else { h.z },
        ));
    }
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let triangles = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        positions,
        triangles,
        ..Default::default()
    }
    .finish(std::path::Path::new("box"))
    .unwrap()
}

/// The box of [`box_mesh`] with hard edges: each face has its own vertices, so shading
/// normals equal the geometric ones.
pub fn faceted_box_mesh(h: Vec3) -> Mesh {
    let shared = box_mesh(h);
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for tri in &shared.triangles {
        let base = positions.len() as u32;
        positions.extend(tri.map(|i| shared.positions[i as usize]));
        triangles.push([base, base + 1, base + 2]);
    }
    let normals = positions
        .chunks(3)
        .flat_map(|p| [(p[1] - p[0]).cross(p[2] - p[0]).normalize(); 3])
        .collect();
    Mesh {
        positions,
        normals,
        triangles,
        ..Default::default()
    }
    .finish(std::path::Path::new("faceted box"))
    .unwrap()
}

/// A square plane in z = 0 of half-size `s` (mm).
pub fn plane_mesh(s: f32) -> Mesh {
    Mesh {
        positions: vec![
            Vec3::new(-s, -s, 0.0),
            Vec3::new(s, -s, 0.0),
            Vec3::new(s, s, 0.0),
            Vec3::new(-s, s, 0.0),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        ..Default::default()
    }
    .finish(std::path::Path::new("plane"))
    .unwrap()
}

/// A world-to-camera pose looking from `eye` at `target` with world +Z up (OpenCV axes).
pub fn look_at(eye: DVec3, target: DVec3) -> Pose {
    let z = (target - eye).normalize();
    let x = z.cross(DVec3::Z).normalize();
    let y = z.cross(x);
    // Rows of R_w2c are the camera axes in world coordinates.
    let r = DMat3::from_cols(x, y, z).transpose();
    Pose::new(r, -(r * eye))
}

/// Möller-Trumbore in f64: the ray parameter of the hit, if any.
pub fn ray_triangle(o: DVec3, d: DVec3, a: DVec3, b: DVec3, c: DVec3) -> Option<f64> {
    let (e1, e2) = (b - a, c - a);
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0).then_some(t)
}

/// The nearest ray parameter at which `o + t d` hits `mesh` (its own frame), by testing every
/// triangle in f64; infinite on a miss.
pub fn closest_hit(mesh: &Mesh, o: DVec3, d: DVec3) -> f64 {
    mesh.triangles
        .iter()
        .filter_map(|tri| {
            let [a, b, c] = tri.map(|i| mesh.positions[i as usize].as_dvec3());
            ray_triangle(o, d, a, b, c)
        })
        .fold(f64::INFINITY, f64::min)
}

/// `n` points of an additive-recurrence (Kronecker) sequence in `[0, 1)^D`, with the
/// generalised golden ratio of dimension `D`: low-discrepancy test inputs that share no code
/// with the renderer's samplers.
pub fn kronecker<const D: usize>(n: usize) -> impl Iterator<Item = [f32; D]> {
    // The unique positive root of x^(D+1) = x + 1.
    let mut g = 2.0f64;
    for _ in 0..64 {
        g = (1.0 + g).powf(1.0 / (D as f64 + 1.0));
    }
    let a: [f64; D] = std::array::from_fn(|k| 1.0 / g.powi(k as i32 + 1));
    (0..n).map(move |i| std::array::from_fn(|k| ((0.5 + a[k] * (i as f64 + 1.0)) % 1.0) as f32))
}

/// Lambert's formula for the irradiance from a uniform polygon of radiance `l`, wholly above
/// the tangent plane of the point `at` with normal `n`.
pub fn polygon_irradiance(l: f64, at: DVec3, n: DVec3, vertices: &[DVec3]) -> f64 {
    let k = vertices.len();
    let mut sum = 0.0;
    for i in 0..k {
        let (a, b) = (
            (vertices[i] - at).normalize(),
            (vertices[(i + 1) % k] - at).normalize(),
        );
        let angle = a.dot(b).clamp(-1.0, 1.0).acos();
        sum += angle * n.dot(a.cross(b).normalize());
    }
    0.5 * l * sum.abs()
}

/// Meshes placed by model-to-world transforms with materials, ready to trace.
pub struct PlacedScene {
    pub meshes: Vec<Mesh>,
    pub placed: Vec<(usize, glam::Affine3A, pam_render::scene::Material)>,
}

impl PlacedScene {
    /// Builds the accelerator and the shading instances and hands them to `f`.
    pub fn with_accel<R>(
        &self,
        f: impl FnOnce(&pam_render::accel::SceneAccel, &[pam_render::scene::ShadingInstance]) -> R,
    ) -> R {
        use pam_render::accel::{Blas, Instance, SceneAccel};
        let blases: Vec<Blas> = self.meshes.iter().map(Blas::build).collect();
        let instances = self
            .placed
            .iter()
            .map(|&(blas, model_to_world, _)| Instance {
                blas,
                model_to_world,
            })
            .collect();
        let accel = SceneAccel::build(blases.iter().collect(), instances);
        let shading: Vec<pam_render::scene::ShadingInstance> = self
            .placed
            .iter()
            .map(
                |&(m, model_to_world, material)| pam_render::scene::ShadingInstance {
                    mesh: &self.meshes[m],
                    model_to_world,
                    material,
                },
            )
            .collect();
        f(&accel, &shading)
    }
}
