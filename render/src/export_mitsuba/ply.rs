//! Binary PLY meshes as Mitsuba 3's `ply` shape reads them: positions, optional normals,
//! texture coordinates and float vertex colours, and triangles.

use std::path::Path;

use glam::{Affine3A, Vec2, Vec3};
use scenes::{Mesh, Result};

/// What a written mesh carries per vertex besides its position.
pub struct PlyVertexData<'a> {
    pub normals: bool,
    /// Texture coordinates, top-left origin (Mitsuba's convention for PLY, as pam's).
    pub uvs: Option<&'a [Vec2]>,
    /// Linear RGB per vertex (Mitsuba's `vertex_color` attribute).
    pub colours: Option<&'a [Vec3]>,
}

/// Writes `mesh` transformed by `to_world` (rigid) as a binary little-endian PLY, atomically.
pub fn write_ply(
    path: &Path,
    mesh: &Mesh,
    to_world: &Affine3A,
    data: &PlyVertexData,
) -> Result<()> {
    let n = mesh.positions.len();
    let normals = data.normals && mesh.normals.len() == n;
    let mut header = format!(
        "ply\nformat binary_little_endian 1.0\ncomment pam-render export-mitsuba\n\
         element vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
    );
    if normals {
        header += "property float nx\nproperty float ny\nproperty float nz\n";
    }
    if data.uvs.is_some() {
        header += "property float u\nproperty float v\n";
    }
    if data.colours.is_some() {
        header += "property float r\nproperty float g\nproperty float b\n";
    }
    header += &format!(
        "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        mesh.triangles.len()
    );
    let mut bytes = header.into_bytes();
    let put = |v: Vec3, out: &mut Vec<u8>| {
        for c in v.to_array() {
            out.extend_from_slice(&c.to_le_bytes());
        }
    };
    for i in 0..n {
        put(to_world.transform_point3(mesh.positions[i]), &mut bytes);
        if normals {
            let nrm = to_world
                .transform_vector3(mesh.normals[i])
                .normalize_or_zero();
            put(nrm, &mut bytes);
        }
        if let Some(uvs) = data.uvs {
            for c in uvs[i].to_array() {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        if let Some(colours) = data.colours {
            put(colours[i], &mut bytes);
        }
    }
    for t in &mesh.triangles {
        bytes.push(3);
        for &i in t {
            bytes.extend_from_slice(&(i as i32).to_le_bytes());
        }
    }
    scenes::io::write_atomic(path, &bytes)
}
