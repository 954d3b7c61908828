//! glTF 2.0 reader (`.gltf` with embedded, base64 or external buffers, and `.glb`) via `gltf`.
//!
//! Every triangle primitive (triangles, strips, fans) of every node of the default scene (else
//! the first scene) is merged into one mesh, in scene coordinates: node transforms are applied
//! to positions and, with the inverse-transpose, to normals; a mirroring transform reverses the
//! winding so triangles stay counter-clockwise. `COLOR_0` (linear in glTF) becomes sRGB vertex
//! colours; the base-colour texture of the first textured material becomes the mesh texture
//! (glTF UVs already have a top-left origin). Points and lines are skipped with a warning; a
//! missing or broken image is a warning and the mesh falls back to colours.

use std::path::Path;
use std::sync::Arc;

use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::mesh::Mode;

use super::{LoadOptions, Mesh, texture};
use crate::error::{Error, Result};

/// Reads a glTF or GLB file. The mesh is not yet validated; [`Mesh::load`] calls
/// [`Mesh::finish`].
pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh> {
    let gltf = match gltf::Gltf::open(path) {
        Ok(g) => g,
        Err(gltf::Error::Io(e)) => return Err(Error::io(path, e)),
        Err(e) => return Err(Error::format(path, "document", e.to_string())),
    };
    let base = path.parent().unwrap_or(Path::new(""));
    let buffers = gltf::import_buffers(&gltf.document, Some(base), gltf.blob.clone())
        .map_err(|e| Error::format(path, "buffers", e.to_string()))?;
    let doc = &gltf.document;
    let Some(scene) = doc.default_scene().or_else(|| doc.scenes().next()) else {
        return Err(Error::format(
            path,
            "scenes",
            "the file has no scene; expected one",
        ));
    };

    let mut acc = Accumulator::default();
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                let place = format!("mesh {} primitive {}", mesh.index(), prim.index());
                acc.add(path, &place, &prim, &buffers, world)?;
            }
        }
        stack.extend(node.children().map(|c| (c, world)));
    }
    if acc.mesh.positions.is_empty() {
        return Err(Error::format(
            path,
            format!("scene {}", scene.index()),
            "no triangle primitive in the scene; expected at least one",
        ));
    }

    let mut mesh = acc.finish();
    if let Some((image, name)) = acc.texture {
        if super::gltf_checks::image_source_is_complete(doc, image.index()) {
            mesh.texture = load_image(path, base, &image, &buffers, &name, options)?.map(Arc::new);
        } else {
            tracing::warn!(
                "{}: image {} of {name} has neither a uri nor a bufferView with a mimeType; \
                 using colours instead",
                path.display(),
                image.index()
            );
        }
    }
    if mesh.texture.is_none() && mesh.colors.is_none() && acc.any_factor {
        mesh.colors = Some(acc.factor_colors);
    }
    Ok(mesh)
}

/// Primitives merged so far. Attributes that only some primitives have are padded for the
/// others (UV zero, colour white or the material's base colour), since a mesh has them per
/// vertex or not at all.
#[derive(Default)]
struct Accumulator<'a> {
    mesh: Mesh,
    uvs: Vec<Option<Vec2>>,
    colors: Vec<Option<[u8; 3]>>,
    /// The material base colour of every vertex, used when there is neither texture nor
    /// `COLOR_0`.
    factor_colors: Vec<[u8; 3]>,
    any_factor: bool,
    texture: Option<(gltf::Image<'a>, String)>,
}

impl<'a> Accumulator<'a> {
    fn add(
        &mut self,
        path: &Path,
        place: &str,
        prim: &gltf::Primitive<'a>,
        buffers: &[gltf::buffer::Data],
        world: Mat4,
    ) -> Result<()> {
        let mode = prim.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            tracing::warn!(
                "{}: {place} is {mode:?}, not triangles; skipped",
                path.display()
            );
            return Ok(());
        }
        super::gltf_checks::check_primitive(path, place, prim, buffers)?;
        let reader = prim.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| Error::format(path, place, "no POSITION attribute"))?
            .map(Vec3::from_array)
            .collect();
        let n = positions.len();
        let base = self.mesh.positions.len() as u32;
        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        self.mesh
            .positions
            .extend(positions.iter().map(|&p| world.transform_point3(p)));
        match reader.read_normals() {
            Some(ns) => self
                .mesh
                .normals
                .extend(ns.map(|v| (normal_matrix * Vec3::from_array(v)).normalize_or_zero())),
            // A zero normal makes `Mesh::finish` recompute them all.
            None => self.mesh.normals.extend(std::iter::repeat_n(Vec3::ZERO, n)),
        }

        let material = prim.material();
        let pbr = material.pbr_metallic_roughness();
        let tex_info = pbr.base_color_texture();
        let tex_set = tex_info.as_ref().map_or(0, |t| t.tex_coord());
        match reader.read_tex_coords(tex_set) {
            Some(tc) => self
                .uvs
                .extend(tc.into_f32().map(|t| Some(Vec2::from_array(t)))),
            None => self.uvs.extend(std::iter::repeat_n(None, n)),
        }
        match reader.read_colors(0) {
            Some(c) => self
                .colors
                .extend(c.into_rgb_f32().map(|c| Some(c.map(linear_to_srgb_byte)))),
            None => self.colors.extend(std::iter::repeat_n(None, n)),
        }
        let factor = pbr.base_color_factor();
        let factor_rgb = [factor[0], factor[1], factor[2]].map(linear_to_srgb_byte);
        self.any_factor |= material.index().is_some();
        // A mesh has one set of surface factors: the first material's.
        if self.mesh.surface.is_none() && material.index().is_some() {
            self.mesh.surface = Some(super::SurfaceFactors {
                metallic: pbr.metallic_factor().clamp(0.0, 1.0),
                roughness: pbr.roughness_factor().clamp(0.0, 1.0),
            });
        }
        self.factor_colors
            .extend(std::iter::repeat_n(factor_rgb, n));
        if let Some(info) = tex_info {
            let image = info.texture().source();
            match &self.texture {
                None => self.texture = Some((image, place.to_string())),
                Some((first, _)) if first.index() != image.index() => tracing::warn!(
                    "{}: {place} uses image {}, but a mesh holds one texture; it is drawn \
                     with image {}",
                    path.display(),
                    image.index(),
                    first.index()
                ),
                _ => {}
            }
        }

        let indices: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
            return Err(Error::format(
                path,
                place,
                format!("vertex index {bad} is past the primitive's {n} vertices"),
            ));
        }
        let tris = triangles(mode, &indices);
        let mirrored = world.determinant() < 0.0;
        self.mesh
            .triangles
            .extend(tris.into_iter().map(|[a, b, c]| {
                if mirrored {
                    [a + base, c + base, b + base]
                } else {
                    [a + base, b + base, c + base]
                }
            }));
        Ok(())
    }

    fn finish(&mut self) -> Mesh {
        let mut mesh = std::mem::take(&mut self.mesh);
        if self.uvs.iter().any(Option::is_some) {
            mesh.uvs = Some(self.uvs.iter().map(|u| u.unwrap_or(Vec2::ZERO)).collect());
        }
        if self.colors.iter().any(Option::is_some) {
            mesh.colors = Some(
                self.colors
                    .iter()
                    .zip(&self.factor_colors)
                    .map(|(c, f)| c.unwrap_or(*f))
                    .collect(),
            );
        }
        mesh
    }
}

/// Triangles from a primitive's index list in the given (triangle) mode.
fn triangles(mode: Mode, ix: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..ix.len().saturating_sub(2))
            // Every other triangle of a strip is wound the other way round.
            .map(|i| {
                if i % 2 == 0 {
                    [ix[i], ix[i + 1], ix[i + 2]]
                } else {
                    [ix[i + 1], ix[i], ix[i + 2]]
                }
            })
            .collect(),
        Mode::TriangleFan => (1..ix.len().saturating_sub(1))
            .map(|i| [ix[0], ix[i], ix[i + 1]])
            .collect(),
        _ => ix.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
    }
}

fn linear_to_srgb_byte(c: f32) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// Decodes a glTF image (external file, data URI or buffer view); failures are warnings.
fn load_image(
    path: &Path,
    base: &Path,
    image: &gltf::Image,
    buffers: &[gltf::buffer::Data],
    place: &str,
    options: &LoadOptions,
) -> Result<Option<super::Texture>> {
    if options.skip_textures {
        return Ok(None);
    }
    let (bytes, mime) = match image.source() {
        gltf::image::Source::View { view, mime_type } => {
            let data = buffers
                .get(view.buffer().index())
                .map_or(&[][..], |d| &d.0[..]);
            let end = view.offset().saturating_add(view.length()).min(data.len());
            (data[view.offset().min(end)..end].to_vec(), Some(mime_type))
        }
        gltf::image::Source::Uri { uri, mime_type } => {
            // gltf reads data URIs and (percent-decoded) relative files alike.
            match gltf::buffer::Data::from_source(gltf::buffer::Source::Uri(uri), Some(base)) {
                Ok(d) => (d.0, mime_type),
                Err(e) => {
                    let what = if uri.starts_with("data:") {
                        format!("image {} (a data URI)", image.index())
                    } else {
                        base.join(uri).display().to_string()
                    };
                    tracing::warn!(
                        "{}: texture {what} of {place} cannot be read ({e}); using colours \
                         instead",
                        path.display()
                    );
                    return Ok(None);
                }
            }
        }
    };
    let format = mime.and_then(image::ImageFormat::from_mime_type);
    let name = format!("{} image {}", path.display(), image.index());
    texture::load_bytes(&bytes, format, &name, options)
}
