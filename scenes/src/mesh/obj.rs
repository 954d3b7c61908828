//! Wavefront OBJ reader (with MTL materials and the `map_Kd` texture) via `tobj`.
//!
//! All objects and groups of the file merge into one mesh. Faces are triangulated and the
//! position/UV/normal indices unified (`tobj`'s `triangulate` and `single_index`), so a vertex
//! on a UV seam appears once per UV. OBJ's `v` has its origin at the bottom of the image; it is
//! flipped (`v' = 1 - v`) into [`Mesh::uvs`]'s top-left convention.
//!
//! A missing MTL or texture is a warning. Without a texture the mesh keeps the OBJ's vertex
//! colours, or else gets its materials' `Kd` as vertex colours, or else no colour at all.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};

use super::{LoadOptions, Mesh, texture};
use crate::error::{Error, Result};

/// Colour given to the parts of a merged mesh that have neither vertex colours nor a `Kd`
/// while other parts do (every vertex needs one once any has one): a neutral light grey.
const NO_MATERIAL_COLOR: [u8; 3] = [180, 180, 180];

/// Reads an OBJ file with its materials and texture. The mesh is not yet validated;
/// [`Mesh::load`] calls [`Mesh::finish`].
pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = LineCounter::new(BufReader::new(file));
    let obj_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    // Which folder each material came from, so `map_Kd` resolves relative to its MTL.
    let material_dirs: RefCell<HashMap<String, PathBuf>> = RefCell::default();
    // tobj's `merging`/`reordering` features (which another crate could switch on) add
    // fields; the update keeps this compiling then.
    #[allow(clippy::needless_update)]
    let tobj_options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        // A point or line in a triangulated index list would shift every later triangle.
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let loaded = tobj::load_obj_buf(&mut reader, &tobj_options, |mtl| {
        let full = obj_dir.join(mtl);
        // tobj unwraps a colour line with fewer than three numbers: such an MTL is as broken
        // as one that does not parse, and falls back the same way.
        let loaded = std::panic::catch_unwind(|| tobj::load_mtl(&full))
            .unwrap_or(Err(tobj::LoadError::MaterialParseError));
        match loaded {
            Ok(result) => {
                let dir = full.parent().unwrap_or(Path::new("")).to_path_buf();
                let mut dirs = material_dirs.borrow_mut();
                for m in &result.0 {
                    dirs.insert(m.name.clone(), dir.clone());
                }
                Ok(result)
            }
            Err(e) => {
                tracing::warn!(
                    "{}: material library {} cannot be loaded ({e}); using default colours",
                    path.display(),
                    full.display()
                );
                Err(e)
            }
        }
    });
    let (models, materials) = match loaded {
        Ok(x) => x,
        Err(e) => return Err(tobj_error(path, e, reader.line())),
    };
    // tobj parses a cut-off last line as far as it goes (a face list cut after its first
    // faces loads without the rest), so a data statement without its newline is refused.
    if let Some(keyword) = reader.unterminated_statement() {
        return Err(Error::format(
            path,
            format!("line {}", reader.line()),
            format!(
                "the file ends inside a `{keyword}` statement, with no newline after it: it \
                 looks cut off; expected a complete OBJ file ending in a newline"
            ),
        ));
    }
    // The MTL failures were already reported by the loader above.
    let materials = materials.unwrap_or_default();
    let material_dirs = material_dirs.into_inner();

    let mut mesh = Mesh::default();
    let any_uvs = models.iter().any(|m| !m.mesh.texcoords.is_empty());
    let mut uvs = Vec::new();
    let mut normals_complete = true;
    // Per model: vertex colours if the OBJ has them (`v x y z r g b`).
    let mut vertex_colors: Vec<Option<Vec<[u8; 3]>>> = Vec::new();
    let mut texture_file: Option<(PathBuf, String)> = None;
    for model in &models {
        let m = &model.mesh;
        let n = m.positions.len() / 3;
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| Vec3::new(p[0], p[1], p[2])),
        );
        if m.normals.len() == 3 * n {
            mesh.normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|p| Vec3::new(p[0], p[1], p[2])),
            );
        } else {
            normals_complete = false;
        }
        if any_uvs {
            if m.texcoords.len() == 2 * n {
                uvs.extend(
                    m.texcoords
                        .chunks_exact(2)
                        .map(|t| Vec2::new(t[0], 1.0 - t[1])),
                );
            } else {
                if !m.texcoords.is_empty() {
                    tracing::warn!(
                        "{}: object {:?} has texture coordinates on only some faces; \
                         its UVs are set to 0",
                        path.display(),
                        model.name
                    );
                }
                uvs.extend(std::iter::repeat_n(Vec2::ZERO, n));
            }
        }
        vertex_colors.push((m.vertex_color.len() == 3 * n && n > 0).then(|| {
            m.vertex_color
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]].map(unit_to_byte))
                .collect()
        }));
        if m.indices.len() % 3 != 0 {
            return Err(Error::format(
                path,
                format!("object {:?}", model.name),
                "the triangulated index list is not a multiple of 3",
            ));
        }
        mesh.triangles.extend(
            m.indices
                .chunks_exact(3)
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        let material = m.material_id.and_then(|i| materials.get(i));
        if let Some((mat, tex)) =
            material.and_then(|mat| Some((mat, mat.diffuse_texture.as_ref()?)))
        {
            let dir = material_dirs.get(&mat.name).unwrap_or(&obj_dir);
            let resolved = resolve_texture(dir, &obj_dir, tex);
            match &texture_file {
                None => texture_file = Some((resolved, model.name.clone())),
                Some((first, _)) if *first != resolved => tracing::warn!(
                    "{}: object {:?} uses texture {}, but a mesh holds one texture; it is \
                     drawn with {}",
                    path.display(),
                    model.name,
                    resolved.display(),
                    first.display()
                ),
                _ => {}
            }
        }
    }
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(non_finite_vertex_error(path, i));
    }
    if !normals_complete {
        // `Mesh::finish` recomputes all normals when any is missing.
        mesh.normals.clear();
    }
    if any_uvs {
        mesh.uvs = Some(uvs);
    }
    if let Some((tex_path, _)) = &texture_file {
        if mesh.uvs.is_some() {
            mesh.texture = texture::load(tex_path, options)?.map(Arc::new);
        } else {
            tracing::warn!(
                "{}: material texture {} ignored: the OBJ has no texture coordinates",
                path.display(),
                tex_path.display()
            );
        }
    }

    let has_vertex_colors = vertex_colors.iter().any(Option::is_some);
    if has_vertex_colors || mesh.texture.is_none() {
        mesh.colors = fallback_colors(&models, &materials, &vertex_colors);
    }
    // The first material with a Phong exponent gives the roughness (a mesh has one).
    mesh.surface = models
        .iter()
        .filter_map(|m| materials.get(m.mesh.material_id?)?.shininess)
        .next()
        .map(super::SurfaceFactors::from_phong_exponent);
    Ok(mesh)
}

/// Vertex colours for the whole mesh: each object's own vertex colours, else its material's
/// `Kd`, else [`NO_MATERIAL_COLOR`]; `None` when no object has either.
fn fallback_colors(
    models: &[tobj::Model],
    materials: &[tobj::Material],
    vertex_colors: &[Option<Vec<[u8; 3]>>],
) -> Option<Vec<[u8; 3]>> {
    let kd = |m: &tobj::Model| {
        let mat = materials.get(m.mesh.material_id?)?;
        Some(mat.diffuse?.map(unit_to_byte))
    };
    if vertex_colors.iter().all(Option::is_none) && models.iter().all(|m| kd(m).is_none()) {
        return None;
    }
    let mut colors = Vec::new();
    for (m, own) in models.iter().zip(vertex_colors) {
        match own {
            Some(c) => colors.extend_from_slice(c),
            None => {
                let n = m.mesh.positions.len() / 3;
                colors.extend(std::iter::repeat_n(kd(m).unwrap_or(NO_MATERIAL_COLOR), n));
            }
        }
    }
    Some(colors)
}

fn unit_to_byte(c: f32) -> u8 {
    (c * 255.0).round().clamp(0.0, 255.0) as u8
}

/// `map_Kd` may carry options before the file name (`-bm 0.5 tex.png`) and Windows
/// separators; try the name as written first, then its last word, beside the MTL and then
/// beside the OBJ. The first candidate is returned if none exists, so the warning names it.
fn resolve_texture(mtl_dir: &Path, obj_dir: &Path, name: &str) -> PathBuf {
    let name = name.trim().replace('\\', "/");
    let last = name.split_whitespace().last().unwrap_or(&name).to_string();
    let candidates = [
        mtl_dir.join(&name),
        mtl_dir.join(&last),
        obj_dir.join(&name),
        obj_dir.join(&last),
    ];
    candidates
        .iter()
        .find(|p| p.is_file())
        .unwrap_or(&candidates[0])
        .clone()
}

fn tobj_error(path: &Path, e: tobj::LoadError, line: usize) -> Error {
    use tobj::LoadError as E;
    match e {
        // tobj resolves indices when an object ends, not on the face's line: find the line.
        E::FaceVertexOutOfBounds | E::FaceTexCoordOutOfBounds | E::FaceNormalOutOfBounds => {
            match find_bad_face(path) {
                Some((line, msg)) => Error::format(path, format!("line {line}"), msg),
                None => Error::format(path, "faces", format!("{e}")),
            }
        }
        E::OpenFileFailed | E::ReadError => {
            Error::format(path, format!("line {line}"), format!("{e}"))
        }
        _ => Error::format(
            path,
            format!("line {line}"),
            format!("{e}; expected a valid OBJ statement"),
        ),
    }
}

/// The first face line whose index points past the file's `v`, `vt` or `vn` list.
fn find_bad_face(path: &Path) -> Option<(usize, String)> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut counts = [0i64; 3];
    for l in text.lines() {
        match l.split_whitespace().next() {
            Some("v") => counts[0] += 1,
            Some("vt") => counts[1] += 1,
            Some("vn") => counts[2] += 1,
            _ => {}
        }
    }
    let names = ["vertices", "texture coordinates", "normals"];
    let mut seen = [0i64; 3];
    for (i, l) in text.lines().enumerate() {
        let mut words = l.split_whitespace();
        match words.next() {
            Some("v") => seen[0] += 1,
            Some("vt") => seen[1] += 1,
            Some("vn") => seen[2] += 1,
            Some("f") => {
                for corner in words {
                    for (k, idx) in corner.split('/').enumerate().take(3) {
                        let Ok(idx) = idx.parse::<i64>() else {
                            continue;
                        };
                        // Negative indices count back from the last one seen so far.
                        let abs = if idx < 0 { seen[k] + idx + 1 } else { idx };
                        if abs < 1 || abs > counts[k] {
                            return Some((
                                i + 1,
                                format!(
                                    "face index {idx} is outside the file's {} {}",
                                    counts[k], names[k]
                                ),
                            ));
                        }
                    }
                }
            }
            _ => {}
        }
    }
    None
}

/// Names the `v` line of a non-finite vertex (tobj parses `nan` and `inf` as numbers).
fn non_finite_vertex_error(path: &Path, merged_index: usize) -> Error {
    let found = std::fs::read_to_string(path).ok().and_then(|text| {
        text.lines().enumerate().find_map(|(i, l)| {
            let mut words = l.split_whitespace();
            (words.next() == Some("v")
                && words
                    .take(3)
                    .any(|w| w.parse::<f32>().is_ok_and(|v| !v.is_finite())))
            .then(|| (i + 1, l.trim().to_string()))
        })
    });
    match found {
        Some((line, text)) => Error::format(
            path,
            format!("line {line}"),
            format!("vertex {text:?} is not finite; expected finite coordinates"),
        ),
        None => Error::format(
            path,
            format!("vertex {merged_index}"),
            "position is not finite; expected finite coordinates",
        ),
    }
}

/// Counts the lines tobj has consumed, so its errors (which carry none) can name the line.
struct LineCounter<R> {
    inner: R,
    newlines: usize,
    at_line_start: bool,
    /// The start of the current line (at most [`TAIL_BYTES`]), for its keyword.
    tail: Vec<u8>,
}

/// How much of the current line [`LineCounter`] keeps: enough for any OBJ keyword.
const TAIL_BYTES: usize = 16;

/// OBJ statements that carry geometry: one cut short loses data.
const DATA_KEYWORDS: [&str; 7] = ["v", "vt", "vn", "vp", "f", "l", "p"];

impl<R: BufRead> LineCounter<R> {
    fn new(inner: R) -> Self {
        Self {
            inner,
            newlines: 0,
            at_line_start: true,
            tail: Vec::new(),
        }
    }

    /// The keyword of the last line when the input ended inside it (no newline after it) and
    /// it is a geometry statement.
    fn unterminated_statement(&self) -> Option<String> {
        if self.at_line_start {
            return None;
        }
        let text = String::from_utf8_lossy(&self.tail);
        let keyword = text.split_whitespace().next()?;
        DATA_KEYWORDS
            .contains(&keyword)
            .then(|| keyword.to_string())
    }

    /// The 1-based number of the line read last (tobj reads a whole line, then parses it).
    fn line(&self) -> usize {
        if self.at_line_start {
            self.newlines.max(1)
        } else {
            self.newlines + 1
        }
    }
}

impl<R> LineCounter<R> {
    fn count(&mut self, bytes: &[u8]) {
        if let Some(&last) = bytes.last() {
            self.newlines += bytes.iter().filter(|&&b| b == b'\n').count();
            self.at_line_start = last == b'\n';
            let line = match bytes.iter().rposition(|&b| b == b'\n') {
                Some(i) => {
                    self.tail.clear();
                    &bytes[i + 1..]
                }
                None => bytes,
            };
            let room = TAIL_BYTES.saturating_sub(self.tail.len());
            self.tail.extend_from_slice(&line[..line.len().min(room)]);
        }
    }
}

impl<R: BufRead> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        // The bytes being consumed are the front of the buffer `fill_buf` just returned, so
        // asking for it again does no I/O. (A line is at most a few hundred bytes.)
        let consumed = match self.inner.fill_buf() {
            Ok(buf) => buf[..amt.min(buf.len())].to_vec(),
            Err(_) => Vec::new(),
        };
        self.count(&consumed);
        self.inner.consume(amt);
    }
}
