//! The catalogue on the real LineMod (BOP layout) and YCB-Video (OBJ layout) models in
//! `shared/meshes`: computed info against BOP's models_info.json, names, ids, units,
//! symmetries and subsets.

mod common;

use std::path::Path;

use glam::Vec3;

use scenes::catalogue::{Catalogue, CatalogueOptions, Dataset, LM_BENCHMARK_IDS, ObjectRef};
use scenes::mesh::{LoadOptions, Mesh};
use scenes::model::{ModelInfo, ObjectModel};
use scenes::models_info::read_models_info;

fn geometry_only() -> CatalogueOptions {
    CatalogueOptions {
        mesh: LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Relative error of `got` against `want`, with lengths under 1 mm compared absolutely
/// (a bounding-box minimum can be ~0).
fn rel(got: f64, want: f64) -> f64 {
    (got - want).abs() / want.abs().max(1.0)
}

#[test]
fn computed_lm_info_matches_bop_models_info() {
    let Some(lm) = common::shared("meshes/lm") else {
        return;
    };
    let models = lm.join("models");
    let bop = read_models_info(&models.join("models_info.json")).unwrap();
    for id in LM_BENCHMARK_IDS {
        let path = models.join(format!("obj_{id:06}.ply"));
        let mesh = Mesh::load(&path, &LoadOptions::default()).unwrap();
        let got = ModelInfo::compute(&mesh);
        let want = &bop[&id];
        let e = rel(got.diameter_mm, want.diameter_mm);
        assert!(
            e < 1e-3,
            "obj {id}: diameter {} vs {}",
            got.diameter_mm,
            want.diameter_mm
        );
        for k in 0..3 {
            assert!(
                rel(got.min_mm[k], want.min_mm[k]) < 1e-3,
                "obj {id}: min[{k}] {} vs {}",
                got.min_mm[k],
                want.min_mm[k]
            );
            assert!(
                rel(got.size_mm[k], want.size_mm[k]) < 1e-3,
                "obj {id}: size[{k}] {} vs {}",
                got.size_mm[k],
                want.size_mm[k]
            );
        }
    }
}

#[test]
fn lm_loads_as_bop_with_names_and_symmetries() {
    let Some(lm) = common::shared("meshes/lm") else {
        return;
    };
    let c = Catalogue::load(&lm, &geometry_only()).unwrap();
    assert_eq!(c.dataset, Some(Dataset::LineMod));
    // The shared copy has the 13 benchmark models (no bowl, no cup meshes).
    assert_eq!(c.ids(), LM_BENCHMARK_IDS.to_vec());
    assert_eq!(c.get(1).unwrap().name, "ape");
    assert_eq!(c.by_name("phone").unwrap().id, 15);
    assert_eq!(c.symmetric_ids(), vec![10, 11]);
    // Info comes from the file, not recomputed.
    assert_eq!(c.get(1).unwrap().info.diameter_mm, 102.099);
    assert_eq!(c.get(10).unwrap().info.symmetries_discrete.len(), 1);
    // Millimetres: the iron is 258 mm long.
    let iron = c.by_name("iron").unwrap().mesh.aabb().size();
    assert!((iron.x - 258.226).abs() < 0.5, "{iron}");

    // The models folder itself works too, and the name comes from its parent.
    let eval = Catalogue::load(&lm.join("models_eval"), &geometry_only()).unwrap();
    assert_eq!(eval.len(), 13);
    assert_eq!(eval.get(9).unwrap().name, "duck");
}

#[test]
fn lm_subsets_by_name_and_id() {
    let Some(lm) = common::shared("meshes/lm") else {
        return;
    };
    let mut options = geometry_only();
    options.objects = Some(vec!["duck".into(), ObjectRef::Id(1), "duck".into()]);
    let c = Catalogue::load(&lm, &options).unwrap();
    assert_eq!(c.names(), vec!["ape", "duck"]);

    options.objects = Some(vec!["teapot".into()]);
    let e = Catalogue::load(&lm, &options).unwrap_err().to_string();
    assert!(
        e.contains("\"teapot\"") && e.contains("9 duck") && e.contains("15 phone"),
        "{e}"
    );
    // In models_info.json, but its mesh is absent from the shared copy.
    options.objects = Some(vec!["bowl".into()]);
    let e = Catalogue::load(&lm, &options).unwrap_err().to_string();
    assert!(e.contains("obj_000003.ply"), "{e}");
}

#[test]
fn lm_models_info_saves_and_reads_back() {
    let Some(lm) = common::shared("meshes/lm") else {
        return;
    };
    let mut options = geometry_only();
    options.objects = Some(vec!["eggbox".into(), "ape".into()]);
    let c = Catalogue::load(&lm, &options).unwrap();
    let dir = tempfile::tempdir().unwrap();
    c.save_bop_models_info(dir.path()).unwrap();
    let back = read_models_info(&dir.path().join("models_info.json")).unwrap();
    assert_eq!(back, c.models_info());
    // The eggbox has one discrete symmetry: identity and the flip.
    assert_eq!(c.get(10).unwrap().symmetry_transformations(0.01).len(), 2);
}

#[test]
fn ycbv_loads_as_21_objects_in_millimetres() {
    let Some(ycbv) = common::shared("meshes/ycbv") else {
        return;
    };
    let c = Catalogue::load(&ycbv, &geometry_only()).unwrap();
    assert_eq!(c.ids(), (1..=21).collect::<Vec<u32>>());
    assert_eq!(c.names(), Dataset::YcbVideo.names().to_vec());
    assert_eq!(c.symmetric_ids(), vec![13, 16, 19, 20, 21]);
    // SOURCES.md: the master chef can is 0.1025 x 0.1024 x 0.1402 m.
    let can = c.get(1).unwrap();
    let size = can.info.size_mm;
    for (got, want) in size.iter().zip([102.5, 102.4, 140.2]) {
        assert!((got - want).abs() < 0.1, "{size:?}");
    }
    assert!(can.info.diameter_mm > 140.2 && can.info.diameter_mm < 200.0);
    assert!(can.mesh.texture.is_none());
}

#[test]
fn ycbv_subset_loads_downscaled_textures() {
    let Some(ycbv) = common::shared("meshes/ycbv") else {
        return;
    };
    let options = CatalogueOptions {
        objects: Some(vec!["025_mug".into(), ObjectRef::Id(21)]),
        mesh: LoadOptions {
            max_texture_size: Some(256),
            skip_textures: false,
        },
        ..Default::default()
    };
    let c = Catalogue::load(&ycbv, &options).unwrap();
    assert_eq!(c.ids(), vec![14, 21]);
    let tex = c.by_name("025_mug").unwrap().mesh.texture.clone().unwrap();
    let (w, h) = tex.image.dimensions();
    assert!(w <= 256 && h <= 256 && w.max(h) == 256, "{w}x{h}");
    let e = Catalogue::load(
        &ycbv,
        &CatalogueOptions {
            objects: Some(vec!["mug".into()]),
            ..geometry_only()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("\"mug\"") && e.contains("14 025_mug"), "{e}");
}

#[test]
fn ycb_layout_with_unknown_names_numbers_them_after_21() {
    let Some(ycbv) = common::shared("meshes/ycbv") else {
        return;
    };
    // Copy two objects under new names beside a known one.
    let dir = tempfile::tempdir().unwrap();
    for (from, to) in [
        ("061_foam_brick", "zz_brick"),
        ("061_foam_brick", "aa_brick"),
        ("061_foam_brick", "061_foam_brick"),
    ] {
        let sub = dir.path().join(to);
        std::fs::create_dir_all(&sub).unwrap();
        for file in ["textured.obj", "textured.mtl"] {
            copy(&ycbv.join(from).join(file), &sub.join(file));
        }
    }
    let c = Catalogue::load(dir.path(), &geometry_only()).unwrap();
    assert_eq!(c.ids(), vec![21, 22, 23]);
    assert_eq!(c.names(), vec!["061_foam_brick", "aa_brick", "zz_brick"]);
}

fn tetra(id: u32, name: &str, scale: f32) -> ObjectModel {
    let mesh = Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z]
            .into_iter()
            .map(|p| p * scale)
            .collect(),
        triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        ..Default::default()
    };
    ObjectModel::new(id, name, mesh)
}

#[test]
fn from_models_sorts_and_rejects_duplicates() {
    let c = Catalogue::from_models(vec![tetra(5, "b", 2.0), tetra(2, "a", 1.0)]).unwrap();
    assert_eq!(c.ids(), vec![2, 5]);
    assert_eq!(c.get(5).unwrap().name, "b");
    assert_eq!(c.by_name("a").unwrap().id, 2);
    assert!(c.get(3).is_none() && c.by_name("c").is_none());
    assert_eq!(c.len(), 2);
    assert!(!c.is_symmetric(2) && !c.is_symmetric(99));
    let e = Catalogue::from_models(vec![tetra(1, "a", 1.0), tetra(1, "b", 1.0)]).unwrap_err();
    assert!(e.to_string().contains("id 1"), "{e}");
    let e = Catalogue::from_models(vec![tetra(1, "a", 1.0), tetra(2, "a", 1.0)]).unwrap_err();
    assert!(e.to_string().contains("\"a\""), "{e}");
}

#[test]
fn symmetry_comes_from_info_or_the_densefusion_list() {
    let mut bowl = tetra(13, "024_bowl", 1.0);
    let mut c = Catalogue::from_models(vec![tetra(1, "can", 1.0), bowl.clone()]).unwrap();
    assert!(!c.is_symmetric(13));
    c.dataset = Some(Dataset::YcbVideo);
    assert_eq!(c.symmetric_ids(), vec![13]);
    bowl.info
        .symmetries_continuous
        .push(scenes::model::ContinuousSymmetry {
            axis: [0.0, 0.0, 1.0],
            offset_mm: [0.0; 3],
        });
    let c = Catalogue::from_models(vec![tetra(1, "can", 1.0), bowl]).unwrap();
    assert_eq!(c.symmetric_ids(), vec![13]);
}

#[test]
fn models_info_is_saved_and_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let c = Catalogue::from_models(vec![tetra(2, "a", 10.0), tetra(11, "b", 3.0)]).unwrap();
    c.save_bop_models_info(dir.path()).unwrap();
    let back = read_models_info(&dir.path().join("models_info.json")).unwrap();
    assert_eq!(back, c.models_info());
    assert_eq!(back[&2].diameter_mm, (200.0f64).sqrt());
}

fn copy(from: &Path, to: &Path) {
    std::fs::copy(from, to).unwrap_or_else(|e| panic!("{}: {e}", from.display()));
}
