//! The geometry buffer: what the centre ray of every pixel hits.
//!
//! Depth, instance id and normal come from one ray through each pixel centre (OpenCV
//! convention), never from supersampling, so ground truth is exact and free of blending.

use glam::Vec3;
use rayon::prelude::*;

use crate::accel::{Hit, LANES, PACKET_ROWS, RayPacket, SceneAccel, ScreenBins, band_blocks};
use crate::camera::Camera;

/// Instance id of pixels that hit nothing.
pub const NO_INSTANCE: u32 = u32::MAX;

/// Per-pixel primary-ray results, row-major.
pub struct GBuffer {
    pub width: u32,
    pub height: u32,
    /// Z-depth in mm (not ray length); 0 where the ray hit nothing.
    pub depth_mm: Vec<f32>,
    /// Index of the hit instance, or [`NO_INSTANCE`].
    pub instance: Vec<u32>,
    /// The full hit record per pixel (triangle and barycentrics, for shading).
    pub hits: Vec<Option<Hit>>,
}

impl GBuffer {
    /// Traces the centre ray of every pixel. Rows are traced in parallel; each pixel's result
    /// depends on nothing but its coordinates, so the buffer is identical for any thread count.
    pub fn trace(accel: &SceneAccel, camera: &Camera) -> GBuffer {
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        let c2w = camera.camera_to_world();
        let bins = ScreenBins::new(accel, camera);
        let mut hits: Vec<Option<Hit>> = vec![None; (w * h) as usize];
        // Pixels go in blocks of PACKET_COLS x PACKET_ROWS, one packet each (a block never
        // straddles a 16-pixel screen tile).
        hits.par_chunks_mut((w.max(1) * PACKET_ROWS) as usize)
            .enumerate()
            .for_each(|(band, rows)| {
                let v0 = band as u32 * PACKET_ROWS;
                let rows_here = (rows.len() / w.max(1) as usize) as u32;
                for (u0, block) in band_blocks(w, v0, rows_here) {
                    let mut pixels = [(0u32, 0u32); LANES];
                    let mut rays = Vec::with_capacity(LANES);
                    for (u, v) in block {
                        pixels[rays.len()] = (u, v);
                        rays.push(camera.ray(&c2w, u as f64, v as f64));
                    }
                    let found = bins.closest_packet(accel, u0, v0, &RayPacket::new(&rays));
                    for (&(u, v), hit) in pixels.iter().zip(found).take(rays.len()) {
                        rows[((v - v0) * w + u) as usize] = hit;
                    }
                }
            });
        let depth_mm = hits.iter().map(|h| h.map_or(0.0, |h| h.t)).collect();
        let instance = hits
            .iter()
            .map(|h| h.map_or(NO_INSTANCE, |h| h.instance))
            .collect();
        GBuffer {
            width: w,
            height: h,
            depth_mm,
            instance,
            hits,
        }
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.depth_mm.len()
    }

    pub fn is_empty(&self) -> bool {
        self.depth_mm.is_empty()
    }

    /// Index of pixel (column `u`, row `v`).
    pub fn index(&self, u: u32, v: u32) -> usize {
        (v * self.width + u) as usize
    }
}

/// The interpolated shading normal of a hit in world coordinates, facing the ray origin.
pub fn shading_normal(
    mesh: &scenes::Mesh,
    hit: &Hit,
    model_to_world: &glam::Affine3A,
    ray_dir: Vec3,
) -> Vec3 {
    let [i0, i1, i2] = mesh.triangles[hit.triangle as usize].map(|i| i as usize);
    let (u, v) = (hit.uv.x, hit.uv.y);
    let n = mesh.normals[i0] * (1.0 - u - v) + mesh.normals[i1] * u + mesh.normals[i2] * v;
    let n = model_to_world.transform_vector3(n).normalize_or_zero();
    if n.dot(ray_dir) > 0.0 { -n } else { n }
}

/// Where a ray met a surface, as every shader needs it.
#[derive(Debug, Clone, Copy)]
pub struct SurfaceGeometry {
    /// The hit point on the surface.
    pub position: Vec3,
    /// Origin for secondary rays: `position` moved off the surface along `geometric`.
    pub origin: Vec3,
    /// Unit geometric normal facing the ray origin.
    pub geometric: Vec3,
    /// Unit interpolated normal facing the ray origin (the geometric one where the mesh has
    /// no normals).
    pub shading: Vec3,
}

/// The surface that `hit` (the closest hit of `ray`) found on `instance`, or `None` when the
/// hit names a triangle the mesh does not have.
pub fn surface_at(
    instance: &crate::scene::ShadingInstance,
    ray: &obvhs::ray::Ray,
    hit: &Hit,
) -> Option<SurfaceGeometry> {
    let mesh = instance.mesh;
    let tri = mesh.triangles.get(hit.triangle as usize)?;
    let [p0, p1, p2] = tri.map(|i| mesh.positions[i as usize]);
    let dir = Vec3::from(ray.direction);
    let mut ng = instance
        .model_to_world
        .transform_vector3((p1 - p0).cross(p2 - p0))
        .normalize_or_zero();
    if ng.dot(dir) > 0.0 {
        ng = -ng;
    }
    let mut ns = if mesh.normals.len() == mesh.positions.len() {
        shading_normal(mesh, hit, &instance.model_to_world, dir)
    } else {
        ng
    };
    if ns == Vec3::ZERO {
        ns = ng;
    }
    let p = Vec3::from(ray.origin) + dir * hit.t;
    // Secondary rays start off the surface by more than the hit's rounding error, which grows
    // with the coordinates and the ray length (f32 has 24 bits).
    let eps = 0.01 + 2.0e-5 * (p.abs().max_element() + hit.t * dir.length());
    Some(SurfaceGeometry {
        position: p,
        origin: p + ng * eps,
        geometric: ng,
        shading: ns,
    })
}
