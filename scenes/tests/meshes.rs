//! Mesh readers and the PLY writer against the real shared meshes (counts and extents from
//! `shared/meshes/SOURCES.md`, computed there by an independent Python script) and against
//! small files written by the tests: header variants, round trips, glTF transforms, bad input.
//! The synthetic cases live in the submodules beside this file.

mod common;
mod meshes {
    pub mod gltf_files;
    pub mod obj_off_files;
    pub mod ply_files;
    pub mod support;
}

use std::path::PathBuf;

use glam::Vec3;
use meshes::support::{assert_extent, load, row, small_textures, table};
use scenes::Error;
use scenes::mesh::Mesh;

// ---------------------------------------------------------------------------------------------
// real meshes

#[test]
fn ycbv_objs_load_with_textures() {
    let Some(meshes) = common::shared("meshes") else {
        return;
    };
    let rows = table(&meshes);
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(meshes.join("ycbv"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("textured.obj").is_file())
        .collect();
    dirs.sort();
    assert_eq!(dirs.len(), 21);
    // JPEG decoding dominates; two threads halve the wall time on a shared machine.
    let (a, b) = dirs.split_at(dirs.len() / 2);
    std::thread::scope(|s| {
        for part in [a, b] {
            let rows = &rows;
            s.spawn(move || {
                for dir in part {
                    let path = dir.join("textured.obj");
                    let name = format!(
                        "ycbv/{}/textured.obj",
                        dir.file_name().unwrap().to_string_lossy()
                    );
                    let m = Mesh::load(&path, &small_textures()).unwrap_or_else(|e| panic!("{e}"));
                    let r = row(rows, &name);
                    assert_eq!(m.triangles.len(), 16384, "{name}");
                    assert_eq!(r.tris, 16384, "{name}");
                    // UV seams duplicate vertices; never fewer than the file's `v` lines.
                    assert!(
                        m.positions.len() >= r.verts,
                        "{name}: {}",
                        m.positions.len()
                    );
                    assert_extent(&name, &m, r.extent);
                    let t = m
                        .texture
                        .as_ref()
                        .unwrap_or_else(|| panic!("{name}: no texture"));
                    assert_eq!(t.image.dimensions(), (256, 256), "{name}");
                    let uvs = m.uvs.as_ref().unwrap_or_else(|| panic!("{name}: no UVs"));
                    assert!(
                        uvs.iter().all(|uv| (-0.01..=1.01).contains(&uv.y)),
                        "{name}"
                    );
                    assert_eq!(m.normals.len(), m.positions.len());
                }
            });
        }
    });
}

#[test]
fn linemod_plys_load() {
    let Some(meshes) = common::shared("meshes") else {
        return;
    };
    let rows = table(&meshes);
    let mut n = 0;
    for sub in ["models", "models_eval"] {
        for entry in std::fs::read_dir(meshes.join("lm").join(sub)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_none_or(|e| e != "ply") {
                continue;
            }
            let name = format!("lm/{sub}/{}", path.file_name().unwrap().to_string_lossy());
            let m = load(&path).unwrap_or_else(|e| panic!("{e}"));
            let r = row(&rows, &name);
            assert_eq!(
                (m.positions.len(), m.triangles.len()),
                (r.verts, r.tris),
                "{name}"
            );
            assert_extent(&name, &m, r.extent);
            assert!(m.texture.is_none() && m.uvs.is_none());
            if sub == "models" {
                let colors = m
                    .colors
                    .as_ref()
                    .unwrap_or_else(|| panic!("{name}: no colours"));
                // The files' normals are used (not recomputed): they are unit and per vertex.
                assert_eq!(m.normals.len(), m.positions.len());
                assert!(
                    colors.iter().any(|c| c != &colors[0]),
                    "{name}: one flat colour"
                );
            } else {
                assert!(m.colors.is_none(), "{name}");
            }
            n += 1;
        }
    }
    assert_eq!(n, 26);
}

#[test]
fn linemod_normals_are_the_files() {
    let Some(dir) = common::shared("meshes/lm/models") else {
        return;
    };
    let path = dir.join("obj_000001.ply");
    let m = load(&path).unwrap();
    // First vertex line of obj_000001.ply: -23.0565 17.4191 -6.756 -0.617876 0.77406 -0.138061 148 57 57 255
    assert_eq!(m.positions[0], Vec3::new(-23.0565, 17.4191, -6.756));
    assert_eq!(m.normals[0], Vec3::new(-0.617876, 0.77406, -0.138061));
    assert_eq!(m.colors.as_ref().unwrap()[0], [148, 57, 57]);
}

#[test]
fn modelnet_broken_off_header_matches_the_fixed_copy() {
    let Some(meshes) = common::shared("meshes") else {
        return;
    };
    let rows = table(&meshes);
    for i in 1..=3 {
        let broken = format!("modelnet/ModelNet40/bathtub/bathtub_000{i}.off");
        let fixed = format!("modelnet/ModelNet10/bathtub/train/bathtub_000{i}.off");
        let head = std::fs::read_to_string(meshes.join(&broken)).unwrap();
        assert!(
            !head.starts_with("OFF\n"),
            "{broken} no longer has the quirk"
        );
        let a = load(&meshes.join(&broken)).unwrap_or_else(|e| panic!("{e}"));
        let b = load(&meshes.join(&fixed)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(a, b, "{broken} vs {fixed}");
        let r = row(&rows, &broken);
        assert_eq!((a.positions.len(), a.triangles.len()), (r.verts, r.tris));
        assert_extent(&broken, &a, r.extent);
    }
}

// ---------------------------------------------------------------------------------------------
// any format

#[test]
fn missing_files_are_io_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["none.obj", "none.ply", "none.off", "none.gltf", "none.glb"] {
        let path = dir.path().join(name);
        let e = load(&path).unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{name}: {e:?}");
        assert!(e.to_string().contains(name), "{e}");
    }
}
