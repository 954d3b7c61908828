//! PLY reader and writer (ASCII, binary little and big endian) via `ply-rs-bw`.
//!
//! Vertex properties read: `x y z`, `nx ny nz`, `red green blue` (integer 0..255 or float
//! 0..1), texture coordinates `texture_u texture_v` (bop_toolkit) or `s t` (MeshLab,
//! Blender); faces from `vertex_indices` or `vertex_index` lists of any integer type, polygons
//! fan-triangulated. A header line `comment TextureFile NAME` names the texture image relative
//! to the PLY file (bop_toolkit's convention). PLY's `v` has its origin at the bottom of the
//! image, so it is flipped (`v' = 1 - v`) into [`Mesh::uvs`]'s top-left convention on read and
//! back on write.
//!
//! [`save`] writes what bop_toolkit's `load_ply` reads: `float` positions, normals and UVs,
//! `uchar` colours, `list uchar int vertex_indices` faces, and the texture as a PNG beside
//! the PLY.

use std::io::BufReader;
use std::path::Path;
use std::sync::Arc;

use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{ParseError, Parser, Reader};
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Header, Property, PropertyAccess, PropertyAccessResult,
    PropertyDef, PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::{LoadOptions, Mesh, texture};
use crate::error::{Error, Result};

/// The encoding [`save`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlyFormat {
    Ascii,
    BinaryLittleEndian,
}

/// One vertex or face as read; the parser uses a single element type for every element.
#[derive(Debug, Default)]
struct Record {
    pos: [f32; 3],
    normal: [f32; 3],
    /// Colour channels already scaled to 0..255.
    color: [f32; 3],
    uv: [f32; 2],
    face: Vec<u32>,
    /// The face list held a negative index (kept to report it with the face number).
    negative_index: bool,
}

/// Converts a colour channel: integers are 0..255, floats 0..1.
fn color_channel(p: &Property) -> f32 {
    match *p {
        Property::Float(v) => v * 255.0,
        Property::Double(v) => (v * 255.0) as f32,
        ref other => other.to_f32_lossy().unwrap_or(0.0),
    }
}

impl PropertyAccess for Record {
    fn new() -> Self {
        Self::default()
    }

    fn set_property(&mut self, name: &str, p: Property) -> PropertyAccessResult {
        use PropertyAccessResult::{Ignored, Set, UnsupportedType};
        let slot = match name {
            "x" => &mut self.pos[0],
            "y" => &mut self.pos[1],
            "z" => &mut self.pos[2],
            "nx" => &mut self.normal[0],
            "ny" => &mut self.normal[1],
            "nz" => &mut self.normal[2],
            "texture_u" | "s" => &mut self.uv[0],
            "texture_v" | "t" => &mut self.uv[1],
            "red" | "green" | "blue" => {
                let k = ["red", "green", "blue"].iter().position(|c| *c == name);
                self.color[k.unwrap_or(0)] = color_channel(&p);
                return Set;
            }
            "vertex_indices" | "vertex_index" => {
                return match p.to_u32_list() {
                    Some(list) => {
                        self.face = list;
                        Set
                    }
                    None if matches!(p, Property::ListFloat(_) | Property::ListDouble(_)) => {
                        UnsupportedType
                    }
                    None => {
                        self.negative_index = true;
                        Set
                    }
                };
            }
            _ => return Ignored,
        };
        match p.to_f32_lossy() {
            Some(v) => {
                *slot = v;
                Set
            }
            None => UnsupportedType,
        }
    }
}

/// Reads a PLY file, and its `TextureFile` texture unless `options` skip textures. The mesh is
/// not yet validated; [`Mesh::load`] calls [`Mesh::finish`].
pub fn load(path: &Path, options: &LoadOptions) -> Result<Mesh> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = Reader::new(BufReader::new(file));
    let parser = Parser::<Record>::new();
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| parse_error(path, &e, "header"))?;
    let binary = header.encoding != Encoding::Ascii;

    let vertex_def = header
        .elements
        .get("vertex")
        .ok_or_else(|| Error::format(path, "header", "no `element vertex`; expected one"))?;
    for axis in ["x", "y", "z"] {
        if !vertex_def.properties.contains_key(axis) {
            return Err(Error::format(
                path,
                "header, element vertex",
                format!("no property {axis}; expected x, y and z"),
            ));
        }
    }
    let has = |names: &[&str]| names.iter().all(|n| vertex_def.properties.contains_key(*n));
    let has_normals = has(&["nx", "ny", "nz"]);
    let has_colors = has(&["red", "green", "blue"]);
    let has_uvs = has(&["texture_u", "texture_v"]) || has(&["s", "t"]);
    let face_def = header.elements.get("face");
    if let Some(def) = face_def {
        if !def.properties.contains_key("vertex_indices")
            && !def.properties.contains_key("vertex_index")
        {
            return Err(Error::format(
                path,
                "header, element face",
                "no list property vertex_indices or vertex_index",
            ));
        }
        if def.properties.contains_key("texcoord") {
            tracing::warn!(
                "{}: per-face texcoord lists are not supported and are ignored",
                path.display()
            );
        }
    }

    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for (name, def) in &header.elements {
        // Binary payloads advance the parser's "line" once per element, so the offset from
        // here is the element index.
        let start = reader.line().max(1);
        let elems = parser
            .read_payload_for_element(&mut reader, def, &header)
            .map_err(|e| {
                let place = match e.line() {
                    Some(l) if binary => {
                        format!("element {name} {}", l.saturating_sub(start))
                    }
                    Some(l) => format!("line {l}"),
                    None => format!("element {name}"),
                };
                Error::format(path, place, clean_message(&e))
            })?;
        match name.as_str() {
            "vertex" => vertices = elems,
            "face" => faces = elems,
            _ => {}
        }
    }

    let mut triangles = Vec::with_capacity(faces.len());
    for (f, rec) in faces.iter().enumerate() {
        let idx = &rec.face;
        if rec.negative_index {
            return Err(Error::format(
                path,
                format!("element face {f}"),
                "negative vertex index; expected indices >= 0",
            ));
        }
        if idx.len() < 3 {
            return Err(Error::format(
                path,
                format!("element face {f}"),
                format!("{} vertex indices; expected at least 3", idx.len()),
            ));
        }
        for j in 1..idx.len() - 1 {
            triangles.push([idx[0], idx[j], idx[j + 1]]);
        }
    }

    let mut mesh = Mesh {
        positions: vertices.iter().map(|v| Vec3::from_array(v.pos)).collect(),
        normals: if has_normals {
            vertices
                .iter()
                .map(|v| Vec3::from_array(v.normal))
                .collect()
        } else {
            Vec::new()
        },
        colors: has_colors.then(|| {
            vertices
                .iter()
                .map(|v| v.color.map(|c| c.round().clamp(0.0, 255.0) as u8))
                .collect()
        }),
        uvs: has_uvs.then(|| {
            vertices
                .iter()
                .map(|v| Vec2::new(v.uv[0], 1.0 - v.uv[1]))
                .collect()
        }),
        triangles,
        texture: None,
        surface: None,
    };
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(Error::format(
            path,
            format!("element vertex {i}"),
            format!("position {:?} is not finite", mesh.positions[i]),
        ));
    }
    if let Some(name) = texture_file(&header) {
        let tex_path = path.parent().unwrap_or(Path::new("")).join(name);
        if !has_uvs {
            tracing::warn!(
                "{}: names texture {name} but has no texture_u/texture_v; texture ignored",
                path.display()
            );
        } else if let Some(t) = texture::load(&tex_path, options)? {
            mesh.texture = Some(Arc::new(t));
        }
    }
    Ok(mesh)
}

/// The texture named by a `comment TextureFile NAME` header line.
fn texture_file(header: &Header) -> Option<&str> {
    header.comments.iter().find_map(|c| {
        let name = c.trim().strip_prefix("TextureFile")?.trim();
        (!name.is_empty()).then_some(name)
    })
}

/// ply-rs messages start with `Line N: ` (the place, reported separately) and nest the
/// offending text and the inner errors on tab-indented lines; keep the outer sentence, the
/// text once, and the innermost error.
fn clean_message(e: &ParseError) -> String {
    let text = e.to_string();
    let text = match (e.line(), text.split_once(": ")) {
        (Some(_), Some((head, rest))) if head.starts_with("Line ") => rest,
        _ => &text[..],
    };
    let mut parts = text.split("\n\t").map(str::trim);
    let mut out = parts.next().unwrap_or("").to_string();
    let rest: Vec<&str> = parts.collect();
    if let Some(s) = rest.iter().find(|p| p.starts_with("String:")) {
        out = format!("{out} {}", s.replace("\n", "").replace('\r', ""));
    }
    if let Some(inner) = rest.iter().rev().find(|p| p.starts_with("Error:")) {
        out = format!("{out}; {inner}");
    }
    out.replace('\n', "; ")
}

fn parse_error(path: &Path, e: &ParseError, section: &str) -> Error {
    let place = match e.line() {
        Some(l) => format!("line {l}"),
        None => section.to_string(),
    };
    Error::format(path, place, clean_message(e))
}

/// One vertex or face as written: fixed arrays, so no per-element allocation.
#[derive(Debug, Default)]
struct OutRecord {
    pos: [f32; 3],
    normal: [f32; 3],
    color: [u8; 3],
    uv: [f32; 2],
    tri: [i32; 3],
}

impl PropertyAccess for OutRecord {
    fn new() -> Self {
        Self::default()
    }

    fn get_float(&self, name: &str) -> Option<f32> {
        Some(match name {
            "x" => self.pos[0],
            "y" => self.pos[1],
            "z" => self.pos[2],
            "nx" => self.normal[0],
            "ny" => self.normal[1],
            "nz" => self.normal[2],
            "texture_u" => self.uv[0],
            "texture_v" => self.uv[1],
            _ => return None,
        })
    }

    fn get_uchar(&self, name: &str) -> Option<u8> {
        Some(match name {
            "red" => self.color[0],
            "green" => self.color[1],
            "blue" => self.color[2],
            _ => return None,
        })
    }

    fn get_list_int(&self, name: &str) -> Option<&[i32]> {
        (name == "vertex_indices").then_some(&self.tri[..])
    }
}

/// Writes `mesh` as PLY to `path` (atomically: temporary file, then rename). Positions and
/// normals are always written, colours and UVs when present; with a texture and UVs the
/// texture goes to `<stem>.png` beside the PLY and a `comment TextureFile` line names it.
/// Lengths keep the mesh's unit (BOP models are in mm).
pub fn save(path: &Path, mesh: &Mesh, format: PlyFormat) -> Result<()> {
    mesh.validate(path)?;
    if let Some(&[a, b, c]) = mesh
        .triangles
        .iter()
        .find(|t| t.iter().any(|&i| i > i32::MAX as u32))
    {
        return Err(Error::Invalid(format!(
            "{}: triangle [{a}, {b}, {c}] has an index past i32::MAX; PLY `int` cannot hold it",
            path.display()
        )));
    }
    let mut normals = mesh.normals.clone();
    if normals.len() != mesh.positions.len() {
        let mut m = mesh.clone();
        m.compute_normals();
        normals = m.normals;
    }
    let uvs = mesh.uvs.as_deref();
    let texture = match (&mesh.texture, uvs) {
        (Some(t), Some(_)) => Some(t),
        (Some(_), None) => {
            tracing::warn!(
                "{}: the mesh has a texture but no UVs; the texture is not written",
                path.display()
            );
            None
        }
        _ => None,
    };

    let mut header = Header::new();
    header.encoding = match format {
        PlyFormat::Ascii => Encoding::Ascii,
        PlyFormat::BinaryLittleEndian => Encoding::BinaryLittleEndian,
    };
    let texture_name = texture.map(|_| {
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        // bop_toolkit takes the last whitespace-separated word of the comment as the name.
        format!("{}.png", stem.replace(char::is_whitespace, "_"))
    });
    if let Some(name) = &texture_name {
        header.comments.push(format!("TextureFile {name}"));
    }
    let float = || PropertyType::Scalar(ScalarType::Float);
    let uchar = || PropertyType::Scalar(ScalarType::UChar);
    let mut vertex = ElementDef::new("vertex".into());
    vertex.count = mesh.positions.len();
    for n in ["x", "y", "z", "nx", "ny", "nz"] {
        vertex.properties.add(PropertyDef::new(n.into(), float()));
    }
    if mesh.colors.is_some() {
        for n in ["red", "green", "blue"] {
            vertex.properties.add(PropertyDef::new(n.into(), uchar()));
        }
    }
    if uvs.is_some() {
        for n in ["texture_u", "texture_v"] {
            vertex.properties.add(PropertyDef::new(n.into(), float()));
        }
    }
    let mut face = ElementDef::new("face".into());
    face.count = mesh.triangles.len();
    face.properties.add(PropertyDef::new(
        "vertex_indices".into(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    header.elements.add(vertex);
    header.elements.add(face);

    if let (Some(t), Some(name)) = (texture, &texture_name) {
        let png_path = path.with_file_name(name);
        let mut png = Vec::new();
        t.image
            .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
            .map_err(|e| {
                Error::Invalid(format!("{}: PNG encoding failed: {e}", png_path.display()))
            })?;
        crate::io::write_atomic(&png_path, &png)?;
    }

    crate::io::write_atomic_with(path, |mut out| {
        let writer = Writer::<OutRecord>::new();
        writer.write_header(&mut out, &header)?;
        let write = |out: &mut &mut dyn std::io::Write, rec: &OutRecord, def: &ElementDef| {
            match format {
                PlyFormat::Ascii => writer.write_ascii_element(out, rec, def),
                PlyFormat::BinaryLittleEndian => writer.write_little_endian_element(out, rec, def),
            }
            .map(|_| ())
        };
        let vdef = &header.elements["vertex"];
        let mut rec = OutRecord::default();
        for (i, p) in mesh.positions.iter().enumerate() {
            rec.pos = p.to_array();
            rec.normal = normals[i].to_array();
            if let Some(c) = &mesh.colors {
                rec.color = c[i];
            }
            if let Some(uv) = uvs {
                rec.uv = [uv[i].x, 1.0 - uv[i].y];
            }
            write(&mut out, &rec, vdef)?;
        }
        let fdef = &header.elements["face"];
        for t in &mesh.triangles {
            rec.tri = t.map(|i| i as i32);
            write(&mut out, &rec, fdef)?;
        }
        Ok(())
    })
}
