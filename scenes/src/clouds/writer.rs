//! Writes a classification set in the `modelnet40_normal_resampled` layout (see
//! [`super::resampled`]), so any set made here reads back through that reader.
//!
//! Values are written as Rust's shortest round-trip decimal of each `f32`, so a cloud reads
//! back bit for bit. Every file is replaced atomically ([`crate::io::write_atomic`]); the
//! shape-name and split lists are written last, by [`ResampledWriter::finish`], so a run
//! killed half-way never leaves lists naming files that are not there. Files of an earlier
//! set in the same folder that the new lists do not name are left alone.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::resampled::{MODELNET40, class_of_item, item_path};
use super::{ClassCloudSet, CloudOptions, PointCloud, Split};
use crate::error::{Error, Result};
use crate::io::write_atomic;

/// One written item, as the split lists will name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WrittenItem {
    pub split: Split,
    pub name: String,
}

/// A set being written under one root folder.
#[derive(Debug, Clone)]
pub struct ResampledWriter {
    root: PathBuf,
    prefix: String,
    class_names: Vec<String>,
}

impl ResampledWriter {
    /// A writer for `class_names` (index = class id) under `root`, with the `modelnet40`
    /// list prefix. Names must be usable as folder names and as the class part of item names.
    pub fn new(root: &Path, class_names: Vec<String>) -> Result<ResampledWriter> {
        let mut seen = HashSet::new();
        for name in &class_names {
            let bad = name.is_empty()
                || name.starts_with('.')
                || name.contains(char::is_whitespace)
                || name.contains(['/', '\\', ',']);
            if bad {
                return Err(Error::Invalid(format!(
                    "class name {name:?}: expected a non-empty folder name without spaces, \
                     slashes or commas, not starting with '.'"
                )));
            }
            if !seen.insert(name.as_str()) {
                return Err(Error::Invalid(format!(
                    "class {name:?} is named twice; class names must be unique"
                )));
            }
        }
        Ok(ResampledWriter {
            root: root.to_path_buf(),
            prefix: MODELNET40.to_string(),
            class_names,
        })
    }

    /// Uses another list prefix (`modelnet10` for the 10-class subset).
    pub fn with_prefix(mut self, prefix: &str) -> ResampledWriter {
        self.prefix = prefix.to_string();
        self
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn class_names(&self) -> &[String] {
        &self.class_names
    }

    /// The ModelNet item name of the `number`-th shape of class `class_id`:
    /// `<class>_<number, 4 digits or more>`, e.g. `airplane_0001`.
    pub fn item_name(&self, class_id: usize, number: u64) -> String {
        format!("{}_{number:04}", self.class_names[class_id])
    }

    /// Writes one cloud to `ROOT/<class>/<name>.txt` (`x,y,z,nx,ny,nz`, or `x,y,z` without
    /// normals). `name` must be `<class>_<something>` so the reader finds its class again.
    /// Takes `&self`, so items can be written in parallel.
    pub fn write_item(
        &self,
        class_id: usize,
        split: Split,
        name: &str,
        cloud: &PointCloud,
    ) -> Result<WrittenItem> {
        let class = self.class_names.get(class_id).ok_or_else(|| {
            Error::Invalid(format!(
                "class id {class_id}: the set has {} classes",
                self.class_names.len()
            ))
        })?;
        if class_of_item(name) != Some(class.as_str())
            || name.contains(char::is_whitespace)
            || name.contains(['/', '\\'])
        {
            return Err(Error::Invalid(format!(
                "item name {name:?}: expected {class}_<number> without spaces or slashes \
                 (the reader takes the class from the name)"
            )));
        }
        if cloud.is_empty() {
            return Err(Error::Invalid(format!("item {name:?}: the cloud is empty")));
        }
        let path = item_path(&self.root, class, name);
        write_atomic(&path, format_cloud(cloud)?.as_bytes())?;
        Ok(WrittenItem {
            split,
            name: name.to_string(),
        })
    }

    /// Writes the shape-name list and the train and test lists (items in the given order).
    /// An item named twice is an error.
    pub fn finish(&self, items: &[WrittenItem]) -> Result<()> {
        let mut seen = HashSet::new();
        if let Some(dup) = items.iter().find(|i| !seen.insert(i.name.as_str())) {
            return Err(Error::Invalid(format!(
                "item {:?} is written twice; item names must be unique across both splits",
                dup.name
            )));
        }
        let lines = |names: &mut dyn Iterator<Item = &str>| {
            names.fold(String::new(), |mut s, n| {
                s.push_str(n);
                s.push('\n');
                s
            })
        };
        let prefix = &self.prefix;
        for split in [Split::Train, Split::Test] {
            let mut names = items
                .iter()
                .filter(|i| i.split == split)
                .map(|i| i.name.as_str());
            let path = self.root.join(format!("{prefix}_{}.txt", split.as_str()));
            write_atomic(&path, lines(&mut names).as_bytes())?;
        }
        let mut classes = self.class_names.iter().map(String::as_str);
        let path = self.root.join(format!("{prefix}_shape_names.txt"));
        write_atomic(&path, lines(&mut classes).as_bytes())
    }
}

/// One point a line, `x,y,z[,nx,ny,nz]`, each value the shortest decimal that reads back to
/// the same `f32`. Non-finite values are an error.
pub fn format_cloud(cloud: &PointCloud) -> Result<String> {
    let mut s = String::with_capacity(cloud.len() * 64);
    for (i, p) in cloud.points.iter().enumerate() {
        let normal = cloud.normals.as_ref().map(|n| n[i]);
        let values = p
            .to_array()
            .into_iter()
            .chain(normal.map(|n| n.to_array()).into_iter().flatten());
        for (k, v) in values.enumerate() {
            if !v.is_finite() {
                return Err(Error::Invalid(format!(
                    "point {i}: value {v} is not finite; clouds are written with finite values"
                )));
            }
            if k > 0 {
                s.push(',');
            }
            // `{}` of an f32 is the shortest representation that parses back to it, without
            // exponent notation, which numpy's loadtxt reads as well.
            let _ = write!(s, "{v}");
        }
        s.push('\n');
    }
    Ok(s)
}

/// Writes every item of `source` under `root` in the resampled layout, each cloud made by
/// [`ClassCloudSet::load`] with `options` (e.g. 10000 normalised points with normals from
/// the OFF meshes, as the PointNet++ release has them). Items are made in parallel; the files
/// are the same for any thread count. Returns the number of items written.
pub fn write_set(source: &ClassCloudSet, root: &Path, options: &CloudOptions) -> Result<usize> {
    let writer = ResampledWriter::new(root, source.class_names.clone())?;
    let written: Vec<Result<WrittenItem>> = (0..source.len())
        .into_par_iter()
        .map(|i| {
            let item = &source.items[i];
            let cloud = source.load(i, options)?;
            writer.write_item(item.class_id, item.split, &item.name, &cloud)
        })
        .collect();
    // The first failure in item order, so the error does not depend on thread timing.
    let written = written.into_iter().collect::<Result<Vec<_>>>()?;
    writer.finish(&written)?;
    Ok(written.len())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clouds::Selection;
    use crate::clouds::resampled;
    use glam::Vec3;

    /// Values whose decimal forms are awkward: negative zero, tiny and huge magnitudes,
    /// values with no short decimal.
    fn awkward(k: u32) -> Vec<Vec3> {
        let special = [
            -0.0f32,
            0.1,
            1e-30,
            f32::MIN_POSITIVE,
            f32::from_bits(1), // the smallest subnormal
            f32::MAX,
            -123456.79,
            1.0 / 3.0,
        ];
        (0..40)
            .map(|i| {
                let a = special[(i + k as usize) % special.len()];
                let b = (i as f32 * 0.613 + k as f32).sin();
                Vec3::new(a, b, -b * 1e5)
            })
            .collect()
    }

    #[test]
    fn writer_then_reader_is_bit_exact() {
        let dir = tempfile::tempdir().unwrap();
        let classes = vec!["night_stand".to_string(), "cup".to_string()];
        let writer = ResampledWriter::new(dir.path(), classes.clone()).unwrap();
        let mut clouds = Vec::new();
        let mut written = Vec::new();
        for (k, (class, split)) in [(0, Split::Train), (1, Split::Train), (0, Split::Test)]
            .into_iter()
            .enumerate()
        {
            let points = awkward(k as u32);
            // Normals on the first two only: both file widths round-trip.
            let normals = (k < 2).then(|| points.iter().map(|p| p.normalize_or_zero()).collect());
            let cloud = PointCloud::new(points, normals).unwrap();
            let name = writer.item_name(class, k as u64 + 1);
            written.push(writer.write_item(class, split, &name, &cloud).unwrap());
            clouds.push((name, cloud));
        }
        writer.finish(&written).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.path().join("modelnet40_train.txt")).unwrap(),
            "night_stand_0001\ncup_0002\n"
        );

        let set = ClassCloudSet::open(dir.path()).unwrap();
        assert_eq!(set.class_names, classes);
        assert_eq!(set.len(), 3);
        let options = CloudOptions {
            points: 40,
            normals: true,
            normalize: false,
            selection: Selection::First,
            seed: 0,
        };
        for (i, item) in set.items.iter().enumerate() {
            let (name, want) = &clouds[i];
            assert_eq!(&item.name, name);
            let got = set.load(i, &options).unwrap();
            let bits = |v: &[Vec3]| -> Vec<[u32; 3]> {
                v.iter().map(|p| p.to_array().map(f32::to_bits)).collect()
            };
            assert_eq!(bits(&got.points), bits(&want.points), "{name}");
            assert_eq!(
                got.normals.as_deref().map(bits),
                want.normals.as_deref().map(bits),
                "{name}"
            );
        }
        assert_eq!(set.items[2].split, Split::Test);
        assert_eq!(set.items[2].class_id, 0);
    }

    #[test]
    fn an_off_tree_converts_and_reads_back_identically() {
        let src = tempfile::tempdir().unwrap();
        let tetra = "OFF\n4 4 6\n0 0 0\n2 0 0\n0 2 0\n0 0 2\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n";
        for rel in [
            "b/train/b_0001.off",
            "a/train/a_0001.off",
            "a/test/a_0002.off",
        ] {
            let p = src.path().join(rel);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, tetra).unwrap();
        }
        let off = ClassCloudSet::open(src.path()).unwrap();
        let opts = CloudOptions {
            points: 50,
            normals: true,
            seed: 5,
            ..Default::default()
        };
        let out = tempfile::tempdir().unwrap();
        assert_eq!(write_set(&off, out.path(), &opts).unwrap(), 3);
        let back = resampled::open(out.path(), MODELNET40).unwrap();
        assert_eq!(back.class_names, off.class_names);
        let raw = CloudOptions {
            normalize: false,
            ..opts.clone()
        };
        for (i, item) in off.items.iter().enumerate() {
            let j = back.items.iter().position(|b| b.name == item.name).unwrap();
            assert_eq!(
                (back.items[j].class_id, back.items[j].split),
                (item.class_id, item.split)
            );
            assert_eq!(back.load(j, &raw).unwrap(), off.load(i, &opts).unwrap());
        }
    }

    #[test]
    fn bad_names_and_clouds_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        for bad in [
            vec!["a b"],
            vec!["a/b"],
            vec![""],
            vec!["x", "x"],
            vec![".hidden"],
        ] {
            let names = bad.into_iter().map(String::from).collect();
            assert!(ResampledWriter::new(p, names).is_err());
        }
        let w = ResampledWriter::new(p, vec!["cup".into()]).unwrap();
        let c = PointCloud::new(vec![Vec3::X], None).unwrap();
        let e = w.write_item(0, Split::Train, "mug_0001", &c).unwrap_err();
        assert!(e.to_string().contains("cup_<number>"), "{e}");
        assert!(w.write_item(1, Split::Train, "cup_0001", &c).is_err());
        assert!(
            w.write_item(0, Split::Train, "cup_0001", &PointCloud::default())
                .is_err()
        );
        let nan = PointCloud::new(vec![Vec3::new(0.0, f32::NAN, 0.0)], None).unwrap();
        assert!(w.write_item(0, Split::Train, "cup_0001", &nan).is_err());
        let item = w.write_item(0, Split::Train, "cup_0001", &c).unwrap();
        assert!(w.finish(&[item.clone(), item]).is_err());
        assert_eq!(w.item_name(0, 12345), "cup_12345");
    }
}
