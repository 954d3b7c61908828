//! The scene's environment: the support surface at z = 0 (a floor, or a table top with its
//! edges) and optional walls, as low-poly meshes in world coordinates with UVs and a random
//! procedural texture each (see [`super::textures`]).
//!
//! A handful of triangles per surface: their per-scene BVHs cost nothing to build.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::Mesh;
use scenes::mesh::Texture;
use scenes::preset::{SceneSetup, Support};

use super::textures::{plain_grey, random_texture};
use crate::scene::{Material, Surface};

/// Thickness of a table top, mm: its edges show below the top face.
pub const TABLE_THICKNESS_MM: f32 = 40.0;

/// The support (if visible) and the walls (if any), support first.
pub fn surfaces(scene: &SceneSetup, rng: &mut ChaCha8Rng) -> Vec<Surface> {
    let [sx, sy] = scene.support_size_mm.map(|s| (s.abs() / 2.0) as f32);
    // Everything is drawn whatever the settings, so that switching walls or textures on or
    // off leaves the other draws as they were.
    // Each texture has its own seed, drawn here; it is only generated when it is used.
    let (support_seed, wall_seed): (u64, u64) = (rng.random(), rng.random());
    let support_mat = surface_material(scene, rng);
    let wall_mat = surface_material(scene, rng);
    // Texture repeat period in mm: a plank, a tile group, a noise patch of 15-60 cm.
    let support_period = rng.random_range(150.0..600.0f32);
    let wall_period = rng.random_range(300.0..1200.0f32);
    let mut out = Vec::new();
    let mut quads = Quads::default();
    match scene.support {
        Support::None => {}
        Support::Floor => quads.push_xy(sx, sy, 0.0, support_period),
        Support::Table => {
            quads.push_xy(sx, sy, 0.0, support_period);
            let t = TABLE_THICKNESS_MM;
            quads.push_box_sides(sx, sy, -t, 0.0, support_period, false);
        }
    }
    if !quads.is_empty() {
        out.push(Surface {
            mesh: Arc::new(quads.into_mesh(texture(scene, support_seed))),
            material: support_mat,
        });
    }
    if scene.walls {
        let mut walls = Quads::default();
        let h = scene.wall_height_mm.abs() as f32;
        walls.push_box_sides(sx, sy, 0.0, h, wall_period, true);
        out.push(Surface {
            mesh: Arc::new(walls.into_mesh(texture(scene, wall_seed))),
            material: wall_mat,
        });
    }
    out
}

fn texture(scene: &SceneSetup, seed: u64) -> Arc<Texture> {
    if scene.random_texture {
        random_texture(&mut ChaCha8Rng::seed_from_u64(seed)).1
    } else {
        plain_grey()
    }
}

/// Specular level 0-0.3 and roughness 0.4-1, or the preset's ranges by rescaling the same
/// draws (so that setting them moves no other draw).
fn surface_material(scene: &SceneSetup, rng: &mut ChaCha8Rng) -> Material {
    let specular: f32 = rng.random_range(0.0..0.3);
    let roughness: f32 = rng.random_range(0.4..1.0);
    let rescale = |x: f32, lo: f32, hi: f32, r: Option<scenes::preset::Range<f64>>| match r {
        Some(r) => (r.min + (r.max - r.min) * f64::from((x - lo) / (hi - lo))) as f32,
        None => x,
    };
    Material {
        specular: rescale(specular, 0.0, 0.3, scene.surface_specular),
        roughness: rescale(roughness, 0.4, 1.0, scene.surface_roughness),
        tint: Vec3::ONE,
        metallic: 0.0,
    }
}

/// A mesh being assembled from flat quads with their own vertices (hard edges).
#[derive(Default)]
struct Quads {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
}

impl Quads {
    fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Quad `corners` (counter-clockwise seen from the side it faces) with their UVs.
    fn push(&mut self, corners: [Vec3; 4], uvs: [Vec2; 4]) {
        let n = (corners[1] - corners[0])
            .cross(corners[2] - corners[0])
            .normalize_or_zero();
        let base = self.positions.len() as u32;
        self.positions.extend(corners);
        self.normals.extend([n; 4]);
        self.uvs.extend(uvs);
        self.triangles
            .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
    }

    /// The rectangle `[-sx, sx] x [-sy, sy]` at height `z`, facing +Z.
    fn push_xy(&mut self, sx: f32, sy: f32, z: f32, period: f32) {
        let c = [(-sx, -sy), (sx, -sy), (sx, sy), (-sx, sy)];
        self.push(
            c.map(|(x, y)| Vec3::new(x, y, z)),
            c.map(|(x, y)| Vec2::new(x, y) / period),
        );
    }

    /// The four vertical sides of the box `[-sx, sx] x [-sy, sy] x [z0, z1]`, facing inwards
    /// (walls of a room) or outwards (edges of a table top).
    fn push_box_sides(&mut self, sx: f32, sy: f32, z0: f32, z1: f32, period: f32, inwards: bool) {
        let ring = [
            Vec3::new(-sx, -sy, 0.0),
            Vec3::new(sx, -sy, 0.0),
            Vec3::new(sx, sy, 0.0),
            Vec3::new(-sx, sy, 0.0),
        ];
        let mut along = 0.0;
        for k in 0..4 {
            let (a, b) = (ring[k], ring[(k + 1) % 4]);
            let len = a.distance(b);
            let (a0, b0) = (a + Vec3::Z * z0, b + Vec3::Z * z0);
            let (a1, b1) = (a + Vec3::Z * z1, b + Vec3::Z * z1);
            let (u0, u1) = (along / period, (along + len) / period);
            let (v0, v1) = (z1 / period, z0 / period);
            let uv = [
                Vec2::new(u0, v1),
                Vec2::new(u1, v1),
                Vec2::new(u1, v0),
                Vec2::new(u0, v0),
            ];
            // The ring runs counter-clockwise seen from above, so (a0, b0, b1, a1) faces out.
            if inwards {
                self.push([b0, a0, a1, b1], [uv[1], uv[0], uv[3], uv[2]]);
            } else {
                self.push([a0, b0, b1, a1], uv);
            }
            along += len;
        }
    }

    fn into_mesh(self, texture: Arc<Texture>) -> Mesh {
        Mesh {
            positions: self.positions,
            normals: self.normals,
            uvs: Some(self.uvs),
            colors: None,
            triangles: self.triangles,
            texture: Some(texture),
            surface: None,
        }
    }
}
