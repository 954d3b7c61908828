//! The ModelNet40 mesh layout: `ROOT/<class>/{train,test}/<class>_NNNN.off`.
//!
//! Classes are the sub-folders of `ROOT`, sorted by name (so `airplane` is 0, as in
//! `modelnet40_shape_names.txt`); a class may lack one of the two split folders but must
//! have at least one mesh. Hidden entries and `__MACOSX` are ignored, as are files other than
//! `.off` inside the split folders. Clouds are drawn on the mesh surface, uniformly by area
//! ([`crate::sampling::sample_surface`]), with the triangles' normals. The OFF reader accepts
//! ModelNet's broken `OFF3514 3546 0` first lines.

use std::fs;
use std::path::{Path, PathBuf};

use super::{ClassCloudSet, CloudItem, PointCloud, SetLayout, Split, is_listed};
use crate::error::{Error, Result};
use crate::mesh::{LoadOptions, Mesh};
use crate::sampling::sample_surface;

/// Lists a ModelNet OFF tree; see the module documentation. No mesh is read yet.
pub fn open(root: &Path) -> Result<ClassCloudSet> {
    let mut classes = Vec::new();
    for (name, path) in sorted_entries(root)? {
        if path.is_dir() {
            classes.push((name, path));
        }
    }
    if classes.is_empty() {
        return Err(Error::format(
            root,
            "folder",
            "no class folders; expected ROOT/<class>/{train,test}/<class>_NNNN.off",
        ));
    }
    let mut items = Vec::new();
    let mut class_names = Vec::new();
    for (class_id, (class, class_dir)) in classes.into_iter().enumerate() {
        let before = items.len();
        for split in [Split::Train, Split::Test] {
            let dir = class_dir.join(split.as_str());
            if !dir.is_dir() {
                continue;
            }
            for (name, path) in sorted_entries(&dir)? {
                let is_off = Path::new(&name)
                    .extension()
                    .is_some_and(|e| e.eq_ignore_ascii_case("off"));
                if is_off && path.is_file() {
                    items.push(CloudItem {
                        class_id,
                        split,
                        name: name[..name.len() - 4].to_string(),
                        path,
                    });
                }
            }
        }
        if items.len() == before {
            return Err(Error::format(
                &class_dir,
                "folder",
                format!(
                    "class {class:?} has no meshes; expected {class}/train/*.off or \
                     {class}/test/*.off"
                ),
            ));
        }
        class_names.push(class);
    }
    Ok(ClassCloudSet {
        root: root.to_path_buf(),
        layout: SetLayout::ModelNetOff,
        class_names,
        items,
    })
}

/// `n` points drawn uniformly by area on the mesh at `path` from `seed`, with the unit
/// normals of the triangles they lie on, in the mesh's unit and frame.
pub fn sample_mesh(path: &Path, n: usize, seed: u64) -> Result<PointCloud> {
    let mesh = Mesh::load(
        path,
        &LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
    )?;
    let samples = sample_surface(&mesh, n, seed);
    if samples.len() != n {
        return Err(Error::format(
            path,
            "faces",
            format!(
                "drew {} of {n} points; expected a mesh with surface area",
                samples.len()
            ),
        ));
    }
    let (points, normals) = samples.iter().map(|s| (s.point, s.normal)).unzip();
    PointCloud::new(points, Some(normals))
}

/// The listed entries of a folder as (name, path), sorted by name. Names that are not UTF-8
/// are an error: class and item names end up in text lists.
fn sorted_entries(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let path = entry.path();
        let name = entry.file_name().into_string().map_err(|raw| {
            Error::format(
                dir,
                "folder",
                format!("entry {raw:?} is not UTF-8; expected UTF-8 class and file names"),
            )
        })?;
        if is_listed(&name) {
            out.push((name, path));
        }
    }
    out.sort();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clouds::CloudOptions;
    use glam::Vec3;

    /// The cube [-1, 1]^3 + (10, 20, 30) as six quads, with ModelNet's glued first line.
    const CUBE_BROKEN_HEADER: &str = "OFF8 6 0\n\
        9 19 29\n11 19 29\n11 21 29\n9 21 29\n9 19 31\n11 19 31\n11 21 31\n9 21 31\n\
        4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 2 3 7 6\n4 1 2 6 5\n4 0 4 7 3\n";

    /// A right tetrahedron with its legs on the axes, in the usual two-line header.
    const TETRA: &str = "OFF\n4 4 6\n0 0 0\n2 0 0\n0 2 0\n0 0 2\n\
        3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";

    fn write(root: &Path, rel: &str, text: &str) {
        let p = root.join(rel);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, text).unwrap();
    }

    fn tree() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let r = dir.path();
        write(r, "chair/train/chair_0001.off", TETRA);
        write(r, "chair/train/chair_0002.off", CUBE_BROKEN_HEADER);
        write(r, "chair/train/notes.txt", "not a mesh");
        write(r, "chair/test/chair_0003.off", CUBE_BROKEN_HEADER);
        write(r, "airplane/train/airplane_0001.off", TETRA);
        write(r, ".DS_Store", "");
        write(r, "README.txt", "ModelNet40");
        write(r, "__MACOSX/chair/._x", "");
        dir
    }

    #[test]
    fn lists_classes_sorted_with_splits() {
        let dir = tree();
        let set = open(dir.path()).unwrap();
        assert_eq!(set.class_names, ["airplane", "chair"]);
        let got: Vec<(usize, Split, &str)> = set
            .items
            .iter()
            .map(|i| (i.class_id, i.split, i.name.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (0, Split::Train, "airplane_0001"),
                (1, Split::Train, "chair_0001"),
                (1, Split::Train, "chair_0002"),
                (1, Split::Test, "chair_0003"),
            ]
        );
        assert_eq!(set.class_counts(Split::Train), [1, 2]);
        assert_eq!(set.class_counts(Split::Test), [0, 1]);
        assert_eq!(set.split_indices(Split::Test), [3]);
        // `open` on the root detects the OFF layout.
        assert_eq!(ClassCloudSet::open(dir.path()).unwrap().len(), 4);
    }

    #[test]
    fn broken_header_cube_is_sampled_on_its_faces_and_normalised() {
        let dir = tree();
        let set = open(dir.path()).unwrap();
        let raw = set
            .load(
                2,
                &CloudOptions {
                    normals: true,
                    normalize: false,
                    ..Default::default()
                },
            )
            .unwrap();
        assert_eq!(raw.len(), 1024);
        let centre = Vec3::new(10.0, 20.0, 30.0);
        let normals = raw.normals.as_ref().unwrap();
        for (p, n) in raw.points.iter().zip(normals) {
            let q = (*p - centre).to_array();
            // On a face of the cube, with that face's outward normal: one axis of the normal
            // is +-1, the point's coordinate on it is the same, the others within [-1, 1].
            let n = n.to_array();
            let axis = n
                .iter()
                .position(|c| c.abs() == 1.0)
                .expect("an axis normal");
            assert!((q[axis] - n[axis]).abs() < 1e-5, "{p} {n:?}");
            assert!(q.iter().all(|c| c.abs() < 1.0 + 1e-5), "{p}");
        }
        let c = set.load(2, &CloudOptions::default()).unwrap();
        assert!(c.normals.is_none());
        assert!(c.centroid().length() < 1e-6, "{}", c.centroid());
        let max = c.points.iter().map(|p| p.length()).fold(0.0, f32::max);
        assert!((max - 1.0).abs() < 1e-6, "{max}");
        assert_eq!(c, set.load(2, &CloudOptions::default()).unwrap());
        // Same mesh, other item index: another draw.
        assert_ne!(c, set.load(3, &CloudOptions::default()).unwrap());
    }

    #[test]
    fn errors_name_the_folder_or_file_and_line() {
        let dir = tree();
        fs::create_dir_all(dir.path().join("lamp/train")).unwrap();
        write(dir.path(), "lamp/train/lamp_0001.obj", "");
        let e = open(dir.path()).unwrap_err().to_string();
        assert!(e.contains("lamp") && e.contains("no meshes"), "{e}");

        let empty = tempfile::tempdir().unwrap();
        write(empty.path(), "README.txt", "");
        let e = open(empty.path()).unwrap_err().to_string();
        assert!(e.contains("no class folders"), "{e}");
        assert!(open(&empty.path().join("missing")).is_err());

        let dir = tree();
        write(
            dir.path(),
            "chair/test/chair_0003.off",
            "OFF\n3 1 0\n0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n",
        );
        let set = open(dir.path()).unwrap();
        let e = set
            .load(3, &CloudOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("chair_0003.off") && e.contains("line 4") && e.contains("not a number"),
            "{e}"
        );
        let e = set
            .load(9, &CloudOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("item 9") && e.contains("4 items"), "{e}");
    }
}
