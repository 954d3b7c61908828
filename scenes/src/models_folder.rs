//! The built-in catalogue and writing any catalogue as a self-contained BOP models folder.

use std::path::Path;

use rayon::prelude::*;

use crate::catalogue::Catalogue;
use crate::error::Result;
use crate::mesh::ply::{self, PlyFormat};
use crate::model::ObjectModel;
use crate::procedural::builtin_shapes;

impl Catalogue {
    /// The built-in procedural objects (the default when no model folder is given), ids 1..=N
    /// in [`crate::procedural::builtin_shapes`] order, with their declared symmetries.
    pub fn builtin() -> Catalogue {
        let objects = builtin_shapes()
            .into_par_iter()
            .enumerate()
            .map(|(i, shape)| {
                let mut model = ObjectModel::new(i as u32 + 1, shape.name, shape.mesh);
                model.info.symmetries_continuous = shape.symmetries_continuous;
                model.info.symmetries_discrete = shape.symmetries_discrete;
                model
            })
            .collect();
        Catalogue::from_models(objects).expect("built-in shapes have unique ids and names")
    }

    /// Writes `dir/obj_XXXXXX.ply` (mm, binary little-endian, with normals, colours or UVs and
    /// texture) for every object, `dir/object_names.json` and `dir/models_info.json` (last): the
    /// models folder of a BOP dataset, whatever format the meshes were loaded from, so
    /// bop_toolkit can use it and pam knows the names back.
    pub fn save_bop_models(&self, dir: &Path) -> Result<()> {
        self.objects
            .par_iter()
            .map(|m| {
                let path = dir.join(format!("obj_{:06}.ply", m.id));
                ply::save(&path, &m.mesh, PlyFormat::BinaryLittleEndian)
            })
            .collect::<Result<Vec<()>>>()?;
        self.save_object_names(dir)?;
        self.save_bop_models_info(dir)
    }
}

#[cfg(test)]
mod tests {
    use crate::catalogue::{Catalogue, CatalogueOptions};

    #[test]
    fn builtin_catalogue_round_trips_through_a_bop_models_folder() {
        let cat = Catalogue::builtin();
        assert!(cat.len() >= 8, "{} built-in objects", cat.len());
        assert_eq!(cat.ids(), (1..=cat.len() as u32).collect::<Vec<_>>());
        assert!(cat.is_symmetric(cat.by_name("bowl").unwrap().id));
        assert!(!cat.is_symmetric(cat.by_name("can").unwrap().id));

        let dir = tempfile::tempdir().unwrap();
        let models = dir.path().join("models");
        cat.save_bop_models(&models).unwrap();
        let back = Catalogue::load(dir.path(), &CatalogueOptions::default()).unwrap();
        assert_eq!(back.ids(), cat.ids());
        for (a, b) in cat.iter().zip(back.iter()) {
            assert_eq!(a.name, b.name, "object {}", a.id);
            assert_eq!(a.info, b.info, "object {}", a.id);
            assert_eq!(a.mesh.positions, b.mesh.positions, "object {}", a.id);
            assert_eq!(a.mesh.triangles, b.mesh.triangles, "object {}", a.id);
            assert!(b.mesh.texture.is_some(), "object {} lost its texture", a.id);
        }
    }
}
