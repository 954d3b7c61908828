//! PLY: exact write/read round trips, format variants, texture fallback, errors.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::mesh::ply::{self, PlyFormat};
use scenes::mesh::{Mesh, Texture};

use super::support::*;

fn random_mesh(seed: u64, with_texture: bool) -> Mesh {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = 40;
    let mut v3 = |s: f32| {
        Vec3::new(
            rng.random_range(-s..s),
            rng.random_range(-s..s),
            rng.random_range(-s..s),
        )
    };
    let positions: Vec<Vec3> = (0..n).map(|_| v3(100.0)).collect();
    let normals: Vec<Vec3> = (0..n).map(|_| v3(1.0).normalize()).collect();
    let colors = (0..n)
        .map(|_| [rng.random(), rng.random(), rng.random()])
        .collect();
    // Multiples of 1/1024 survive the `1 - v` flip exactly (see ply.rs).
    let uvs = (0..n)
        .map(|_| {
            Vec2::new(
                rng.random_range(0..=1024) as f32,
                rng.random_range(0..=1024) as f32,
            ) / 1024.0
        })
        .collect();
    let triangles = (0..60)
        .map(|_| {
            let a = rng.random_range(0..n as u32);
            [
                a,
                (a + 1 + rng.random_range(0..10)) % n as u32,
                (a + 12 + rng.random_range(0..10)) % n as u32,
            ]
        })
        .collect();
    let texture = with_texture.then(|| {
        Arc::new(Texture {
            image: image::RgbImage::from_fn(5, 3, |x, y| {
                image::Rgb([x as u8 * 40, y as u8 * 80, 7])
            }),
        })
    });
    Mesh {
        positions,
        normals,
        uvs: Some(uvs),
        colors: Some(colors),
        triangles,
        texture,
        surface: None,
    }
}

#[test]
fn ply_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    for (format, name) in [
        (PlyFormat::Ascii, "a.ply"),
        (PlyFormat::BinaryLittleEndian, "b.ply"),
    ] {
        let mesh = random_mesh(7, true);
        let path = dir.path().join(name);
        ply::save(&path, &mesh, format).unwrap();
        let back = load(&path).unwrap();
        assert_eq!(back.positions, mesh.positions, "{name}");
        assert_eq!(back.normals, mesh.normals, "{name}");
        assert_eq!(back.colors, mesh.colors, "{name}");
        assert_eq!(back.uvs, mesh.uvs, "{name}");
        assert_eq!(back.triangles, mesh.triangles, "{name}");
        assert_eq!(back.texture, mesh.texture, "{name}: the PNG beside it");

        // What bop_toolkit's load_ply expects: the texture comment, float/uchar/int types.
        let bytes = std::fs::read(&path).unwrap();
        let end = bytes
            .windows(11)
            .position(|w| w == b"end_header\n")
            .unwrap();
        let header = String::from_utf8_lossy(&bytes[..end]);
        let stem = name.trim_end_matches(".ply");
        assert!(
            header.contains(&format!("comment TextureFile {stem}.png")),
            "{header}"
        );
        assert!(header.contains("property float texture_v"), "{header}");
        assert!(header.contains("property uchar red"), "{header}");
        assert!(
            header.contains("property list uchar int vertex_indices"),
            "{header}"
        );
        assert!(dir.path().join(format!("{stem}.png")).is_file());
        if format == PlyFormat::Ascii {
            // One element per line, as bop_toolkit reads them.
            let body = String::from_utf8_lossy(&bytes[end + 11..]).to_string();
            assert_eq!(
                body.lines().count(),
                mesh.positions.len() + mesh.triangles.len()
            );
        }
    }
    // Without colours or UVs those properties are left out.
    let mut plain = random_mesh(8, false);
    plain.colors = None;
    plain.uvs = None;
    let path = dir.path().join("plain.ply");
    ply::save(&path, &plain, PlyFormat::BinaryLittleEndian).unwrap();
    let back = load(&path).unwrap();
    assert_eq!(
        (back.colors, back.uvs, back.positions),
        (None, None, plain.positions)
    );
}

#[test]
fn ply_variants_big_endian_float_colours_st_and_polygons() {
    let dir = tempfile::tempdir().unwrap();
    // Big endian, `vertex_index` as a uint list with a ushort count, a quad.
    let mut be = b"ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\n\
property double y\nproperty double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
element face 1\nproperty list ushort uint vertex_index\nend_header\n"
        .to_vec();
    for (i, p) in [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [2.0, 1.0, 0.0],
        [0.0, 1.0, 0.0f64],
    ]
    .iter()
    .enumerate()
    {
        for c in p {
            be.extend(c.to_be_bytes());
        }
        be.extend([i as u8 * 10, 1, 2]);
    }
    be.extend(4u16.to_be_bytes());
    for i in 0..4u32 {
        be.extend(i.to_be_bytes());
    }
    let m = load(&write(dir.path(), "be.ply", &be)).unwrap();
    assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!(m.positions[2], Vec3::new(2.0, 1.0, 0.0));
    assert_eq!(m.colors.as_ref().unwrap()[3], [30, 1, 2]);
    assert!((m.surface_area() - 2.0).abs() < 1e-6);

    // ASCII with float colours 0..1, s/t coordinates and a `short` index list.
    let ascii = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
property float z\nproperty float red\nproperty float green\nproperty float blue\nproperty float s\n\
property float t\nelement face 1\nproperty list uchar short vertex_indices\nend_header\n\
0 0 0 1 0.5 0 0 0\n1 0 0 0 0 0 1 0\n0 1 0 0 0 0 0 1\n3 0 1 2\n";
    let m = load(&write(dir.path(), "st.ply", ascii)).unwrap();
    assert_eq!(m.colors.as_ref().unwrap()[0], [255, 128, 0]);
    assert_eq!(
        m.uvs.as_ref().unwrap()[..],
        [
            Vec2::new(0.0, 1.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 0.0)
        ]
    );
}

#[test]
fn ply_missing_texture_warns_and_keeps_colours() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.ply");
    ply::save(&path, &random_mesh(3, true), PlyFormat::Ascii).unwrap();
    std::fs::remove_file(dir.path().join("t.png")).unwrap();
    let (m, warns) = warnings(|| load(&path).unwrap());
    assert!(m.texture.is_none() && m.colors.is_some() && m.uvs.is_some());
    assert!(warns.iter().any(|w| w.contains("t.png")), "{warns:?}");
}

fn ascii_triangle(vertex_lines: &str, face_lines: &str, nv: usize, nf: usize) -> String {
    format!(
        "ply\nformat ascii 1.0\nelement vertex {nv}\nproperty float x\nproperty float y\n\
         property float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n\
         {vertex_lines}{face_lines}"
    )
}

#[test]
fn ply_errors_name_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let tri = "0 0 0\n1 0 0\n0 1 0\n";
    let cases = [
        // The vertex lines are lines 10..=12.
        (
            "trunc.ply",
            ascii_triangle("0 0 0\n1 0 0\n", "", 3, 1),
            "line 12",
        ),
        (
            "word.ply",
            ascii_triangle("0 0 0\n1 x 0\n0 1 0\n", "3 0 1 2\n", 3, 1),
            "line 11",
        ),
        (
            "nan.ply",
            ascii_triangle("0 0 0\n1 nan 0\n0 1 0\n", "3 0 1 2\n", 3, 1),
            "line 11",
        ),
        (
            "past.ply",
            ascii_triangle(tri, "3 0 1 2\n3 0 1 3\n", 3, 2),
            "face 1",
        ),
        ("neg.ply", ascii_triangle(tri, "3 0 -1 2\n", 3, 1), "face 0"),
        (
            "flat.ply",
            ascii_triangle("0 0 0\n1 0 0\n2 0 0\n", "3 0 1 2\n", 3, 1),
            "surface area",
        ),
        ("nofaces.ply", ascii_triangle(tri, "", 3, 0), "faces"),
        (
            "magic.ply",
            "plx\nformat ascii 1.0\nend_header\n".to_string(),
            "line 1",
        ),
        (
            "nox.ply",
            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float y\nend_header\n0\n".into(),
            "no property x",
        ),
    ];
    for (name, text, place) in cases {
        let e = load_err(&write(dir.path(), name, text));
        assert!(e.contains(place), "{name}: {e}");
    }

    // Binary: cut inside the face list, and corrupt a face's corner count.
    let mesh = random_mesh(5, false);
    let good = dir.path().join("good.ply");
    ply::save(&good, &mesh, PlyFormat::BinaryLittleEndian).unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let cut = write(dir.path(), "cut.ply", &bytes[..bytes.len() - 20]);
    let e = load_err(&cut);
    assert!(e.contains("element face 58"), "{e}");
    let cut = write(
        dir.path(),
        "cutv.ply",
        &bytes[..bytes.len() - 60 * 13 - 100],
    );
    let e = load_err(&cut);
    assert!(e.contains("element vertex"), "{e}");
    let header_end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let mut nan = bytes.clone();
    // Vertex 2's y: 35 bytes per vertex (6 floats, 3 uchars, 2 floats).
    nan[header_end + 2 * 35 + 4..][..4].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = load_err(&write(dir.path(), "nan_binary.ply", &nan));
    assert!(
        e.contains("element vertex 2") && e.contains("not finite"),
        "{e}"
    );
    let mut corrupt = bytes.clone();
    let first_face = bytes.len() - 60 * 13;
    corrupt[first_face] = 200;
    let e = load_err(&write(dir.path(), "corrupt.ply", &corrupt));
    assert!(e.contains("element face"), "{e}");
    let mut corrupt = bytes.clone();
    corrupt[first_face + 1..first_face + 5].copy_from_slice(&1000i32.to_le_bytes());
    let e = load_err(&write(dir.path(), "corrupt_index.ply", &corrupt));
    assert!(e.contains("face 0") && e.contains("1000"), "{e}");
}
