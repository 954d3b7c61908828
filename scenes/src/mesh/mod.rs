//! Triangle meshes and their loaders (OBJ+MTL, glTF/GLB, PLY, OFF).
//!
//! One [`Mesh`] type serves rendering (positions, normals, UVs, colours, texture), model-point
//! sampling and evaluation. Loaders validate what they read: non-finite vertices, faces that
//! index past the vertex list and meshes without area are errors that name the file and the
//! element; a missing texture is a warning and the mesh falls back to vertex or flat colour.

use std::path::Path;
use std::sync::Arc;

use glam::{Vec2, Vec3};

use crate::error::{Error, Result};

/// An RGB texture image, 8-bit sRGB, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Texture {
    pub image: image::RgbImage,
}

impl Texture {
    /// The texel at UV `(u, v)` in [`Mesh::uvs`]'s convention (origin at the top-left of the
    /// image), wrapped into `[0, 1)`, nearest neighbour, as sRGB bytes.
    pub fn sample_nearest(&self, uv: Vec2) -> [u8; 3] {
        let (w, h) = self.image.dimensions();
        let x = ((uv.x - uv.x.floor()) * w as f32) as u32;
        let y = ((uv.y - uv.y.floor()) * h as f32) as u32;
        self.image.get_pixel(x.min(w - 1), y.min(h - 1)).0
    }
}

/// Options for [`Mesh::load`].
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Downscale textures whose larger side exceeds this many pixels (the YCB textures are
    /// 4096x4096, 48 MiB each decoded). `None` keeps them at full size.
    pub max_texture_size: Option<u32>,
    /// Skip decoding textures altogether (geometry-only uses such as evaluation).
    pub skip_textures: bool,
}

/// An indexed triangle mesh. Lengths are in the unit of the file it came from (YCB OBJ files
/// are in metres, BOP PLY files in millimetres); [`crate::catalogue`] converts models to mm.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, one per position (computed, area-weighted, where the file has none).
    pub normals: Vec<Vec3>,
    /// Texture coordinates per position, origin at the **top-left** of the texture image
    /// (glTF convention; OBJ and PLY `v` are flipped on load).
    pub uvs: Option<Vec<Vec2>>,
    /// Vertex colours per position, sRGB bytes.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Counter-clockwise triangles (outward normal by the right-hand rule).
    pub triangles: Vec<[u32; 3]>,
    pub texture: Option<Arc<Texture>>,
    /// The file's own surface parameters, where it has them (glTF's metallic and roughness
    /// factors, an MTL's `Ns`); a physically based renderer may use them instead of drawing
    /// its own.
    pub surface: Option<SurfaceFactors>,
}

/// A mesh file's metallic-roughness parameters, each in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceFactors {
    pub metallic: f32,
    /// Perceptual roughness (the GGX width is its square).
    pub roughness: f32,
}

impl SurfaceFactors {
    /// The roughness of a Phong exponent `ns` (an MTL's `Ns`): the GGX width
    /// `alpha = sqrt(2 / (ns + 2))` whose lobe matches the Phong lobe's (Walter et al. 2007),
    /// as perceptual roughness `sqrt(alpha)`; metallic 0.
    pub fn from_phong_exponent(ns: f32) -> SurfaceFactors {
        let ns = if ns.is_finite() { ns.max(0.0) } else { 0.0 };
        SurfaceFactors {
            metallic: 0.0,
            roughness: (2.0 / (ns + 2.0)).sqrt().sqrt().clamp(0.0, 1.0),
        }
    }
}

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    pub fn size(&self) -> Vec3 {
        self.max - self.min
    }
    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }
}

/// Runs a mesh parser, turning a panic inside it (a parser crate's unchecked index or unwrap
/// on a malformed file) into an error that names the file.
pub(crate) fn guarded<T>(path: &Path, parse: impl FnOnce() -> Result<T>) -> Result<T> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(parse)).unwrap_or_else(|panic| {
        let why = panic
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| panic.downcast_ref::<&str>().copied())
            .unwrap_or("no message");
        Err(Error::format(
            path,
            "document",
            format!("the parser failed on malformed content ({why}); expected a valid file"),
        ))
    })
}

impl Mesh {
    /// Loads a mesh, choosing the reader by extension: `.obj`, `.gltf`/`.glb`, `.ply`, `.off`.
    pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        // The third-party parsers index and unwrap on some malformed files; a panic inside
        // one is this file's error, not the caller's crash.
        let mesh = match ext.as_str() {
            "obj" => guarded(path, || obj::load(path, options))?,
            "gltf" | "glb" => guarded(path, || gltf::load(path, options))?,
            "ply" => guarded(path, || ply::load(path, options))?,
            "off" => off::load(path)?,
            _ => {
                return Err(Error::format(
                    path,
                    "file name",
                    format!(
                        "unknown mesh extension {ext:?}; expected .obj, .gltf, .glb, .ply or .off"
                    ),
                ));
            }
        };
        mesh.finish(path)
    }

    /// Validates a freshly read mesh and fills in what is missing (normals). Every loader ends
    /// here, so the checks are the same for every format.
    pub fn finish(mut self, path: &Path) -> Result<Mesh> {
        self.validate(path)?;
        if self.normals.len() != self.positions.len()
            || self
                .normals
                .iter()
                .any(|n| !n.is_finite() || n.length_squared() < 1e-12)
        {
            self.compute_normals();
        }
        Ok(self)
    }

    /// Checks finiteness, index bounds, per-vertex attribute lengths and non-zero area.
    pub fn validate(&self, path: &Path) -> Result<()> {
        if self.positions.is_empty() {
            return Err(Error::format(
                path,
                "vertices",
                "the mesh has no vertices; expected at least 3",
            ));
        }
        if self.triangles.is_empty() {
            return Err(Error::format(
                path,
                "faces",
                "the mesh has no faces; expected at least 1 triangle",
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::format(
                path,
                format!("vertex {i}"),
                format!(
                    "position {:?} is not finite; expected finite coordinates",
                    self.positions[i]
                ),
            ));
        }
        let n = self.positions.len() as u32;
        for (f, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i >= n) {
                return Err(Error::format(
                    path,
                    format!("face {f}"),
                    format!("vertex index {bad} is past the vertex list (expected < {n})"),
                ));
            }
        }
        let attr_len = |name: &str, len: Option<usize>| match len {
            Some(l) if l != self.positions.len() => Err(Error::format(
                path,
                name.to_string(),
                format!(
                    "{l} values for {} vertices; expected one per vertex",
                    self.positions.len()
                ),
            )),
            _ => Ok(()),
        };
        attr_len("uvs", self.uvs.as_ref().map(Vec::len))?;
        attr_len("colors", self.colors.as_ref().map(Vec::len))?;
        if self.surface_area() <= 0.0 {
            return Err(Error::format(
                path,
                "faces",
                "every triangle is degenerate; expected a mesh with surface area",
            ));
        }
        Ok(())
    }

    /// Area-weighted vertex normals from the triangles' geometric normals.
    pub fn compute_normals(&mut self) {
        let mut acc = vec![Vec3::ZERO; self.positions.len()];
        for t in &self.triangles {
            let [a, b, c] = t.map(|i| self.positions[i as usize]);
            // The cross product's length is twice the area: that is the weight.
            let n = (b - a).cross(c - a);
            for &i in t {
                acc[i as usize] += n;
            }
        }
        self.normals = acc
            .into_iter()
            .map(|n| n.try_normalize().unwrap_or(Vec3::Z))
            .collect();
    }

    /// Total triangle area, in the mesh's unit squared.
    pub fn surface_area(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| self.triangle_area(t) as f64)
            .sum()
    }

    /// Area of one triangle.
    pub fn triangle_area(&self, t: &[u32; 3]) -> f32 {
        let [a, b, c] = t.map(|i| self.positions[i as usize]);
        0.5 * (b - a).cross(c - a).length()
    }

    /// Bounding box of the vertices.
    pub fn aabb(&self) -> Aabb {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for &p in &self.positions {
            min = min.min(p);
            max = max.max(p);
        }
        Aabb { min, max }
    }

    /// Multiplies every position by `factor` (a unit change: 1000 for metres to millimetres).
    pub fn scale(&mut self, factor: f32) {
        for p in &mut self.positions {
            *p *= factor;
        }
    }

    /// Moves every position by `offset`.
    pub fn translate(&mut self, offset: Vec3) {
        for p in &mut self.positions {
            *p += offset;
        }
    }

    /// The colour of a surface point given by triangle `tri` and barycentrics `(u, v)` (`u`
    /// weights vertex 1, `v` vertex 2): texture if present, else vertex colour, else `flat`.
    pub fn color_at(&self, tri: usize, u: f32, v: f32, flat: [u8; 3]) -> [u8; 3] {
        let [i0, i1, i2] = self.triangles[tri].map(|i| i as usize);
        let w0 = 1.0 - u - v;
        if let (Some(tex), Some(uvs)) = (&self.texture, &self.uvs) {
            return tex.sample_nearest(uvs[i0] * w0 + uvs[i1] * u + uvs[i2] * v);
        }
        if let Some(c) = &self.colors {
            let mix = |k: usize| {
                (c[i0][k] as f32 * w0 + c[i1][k] as f32 * u + c[i2][k] as f32 * v)
                    .round()
                    .clamp(0.0, 255.0) as u8
            };
            return [mix(0), mix(1), mix(2)];
        }
        flat
    }
}

pub mod gltf;
mod gltf_checks;
pub mod obj;
pub mod off;
pub mod ply;
pub mod texture;

#[cfg(test)]
mod tests {
    use super::*;

    fn quad() -> Mesh {
        Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            ..Default::default()
        }
    }

    #[test]
    fn finish_computes_normals_and_area() {
        let m = quad().finish(Path::new("quad")).unwrap();
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        assert!((m.surface_area() - 1.0).abs() < 1e-9);
        assert_eq!(m.aabb().size(), Vec3::new(1.0, 1.0, 0.0));
    }

    #[test]
    fn bad_meshes_name_the_element() {
        let mut m = quad();
        m.positions[2].y = f32::NAN;
        let e = m.finish(Path::new("nan.ply")).unwrap_err().to_string();
        assert!(
            e.contains("nan.ply") && e.contains("vertex 2") && e.contains("not finite"),
            "{e}"
        );

        let mut m = quad();
        m.triangles[1][2] = 9;
        let e = m.finish(Path::new("idx.ply")).unwrap_err().to_string();
        assert!(e.contains("face 1") && e.contains("index 9"), "{e}");

        let mut m = quad();
        m.positions = vec![Vec3::ZERO; 4];
        let e = m.finish(Path::new("flat.ply")).unwrap_err().to_string();
        assert!(e.contains("surface area"), "{e}");

        let mut m = quad();
        m.colors = Some(vec![[0, 0, 0]; 3]);
        let e = m.finish(Path::new("c.ply")).unwrap_err().to_string();
        assert!(e.contains("colors") && e.contains("one per vertex"), "{e}");
    }

    #[test]
    fn unknown_extension_is_an_error() {
        let e = Mesh::load(Path::new("model.stl"), &LoadOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("model.stl") && e.contains(".obj"), "{e}");
    }

    #[test]
    fn vertex_colours_interpolate() {
        let mut m = quad();
        m.colors = Some(vec![[0, 0, 0], [255, 0, 0], [0, 255, 0], [0, 0, 255]]);
        assert_eq!(m.color_at(0, 1.0, 0.0, [1, 2, 3]), [255, 0, 0]);
        assert_eq!(m.color_at(0, 0.5, 0.5, [1, 2, 3]), [128, 128, 0]);
        m.colors = None;
        assert_eq!(m.color_at(0, 0.5, 0.5, [1, 2, 3]), [1, 2, 3]);
    }
}
