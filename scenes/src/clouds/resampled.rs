//! The `modelnet40_normal_resampled` layout of PointNet++'s release:
//!
//! ```text
//! ROOT/modelnet40_shape_names.txt   class names, one a line; line i (0-based) is class i
//! ROOT/modelnet40_train.txt         item names (`airplane_0001`), one a line
//! ROOT/modelnet40_test.txt
//! ROOT/<class>/<item>.txt           one point a line: `x,y,z,nx,ny,nz` (10000 in the release)
//! ```
//!
//! An item's class is its name without the last `_NNNN` part (`night_stand_0001` is a
//! `night_stand`), as PointNet++'s `ModelNetDataset` derives it. `shape_names.txt` is accepted
//! when the prefixed file is missing (one version of that loader reads it), and the
//! `modelnet10` prefix selects the 10-class subset's lists. Point files with only `x,y,z`
//! (written by [`super::writer`] for clouds without normals) are read too.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use glam::Vec3;

use super::{ClassCloudSet, CloudItem, PointCloud, Selection, SetLayout, Split};
use crate::error::{Error, Result};
use crate::io::read_text;

/// The list-file prefix of the 40-class set.
pub const MODELNET40: &str = "modelnet40";

/// The shape-name file of a resampled set: `ROOT/<prefix>_shape_names.txt`, else
/// `ROOT/shape_names.txt`; `None` when neither exists.
pub fn shape_names_file(root: &Path, prefix: &str) -> Option<PathBuf> {
    [
        root.join(format!("{prefix}_shape_names.txt")),
        root.join("shape_names.txt"),
    ]
    .into_iter()
    .find(|p| p.is_file())
}

/// The path of item `item` of class `class` under `root`.
pub fn item_path(root: &Path, class: &str, item: &str) -> PathBuf {
    root.join(class).join(format!("{item}.txt"))
}

/// The class part of an item name: everything before the last `_`.
pub fn class_of_item(item: &str) -> Option<&str> {
    item.rsplit_once('_')
        .map(|(class, _)| class)
        .filter(|c| !c.is_empty())
}

/// Lists a resampled set with list-file prefix `prefix` ([`MODELNET40`] or `modelnet10`).
/// Every listed item's file must exist; no point file is read yet.
pub fn open(root: &Path, prefix: &str) -> Result<ClassCloudSet> {
    let names_file = shape_names_file(root, prefix).ok_or_else(|| {
        Error::io(
            root.join(format!("{prefix}_shape_names.txt")),
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                "no shape-name file (nor shape_names.txt) in this folder",
            ),
        )
    })?;
    let class_names = read_shape_names(&names_file)?;
    let mut items = Vec::new();
    let mut seen = HashSet::new();
    for split in [Split::Train, Split::Test] {
        let list = root.join(format!("{prefix}_{}.txt", split.as_str()));
        let text = read_text(&list)?;
        for (line, item) in numbered_lines(&text) {
            let place = format!("line {line}");
            let class = class_of_item(item).ok_or_else(|| {
                Error::format(
                    &list,
                    &place,
                    format!("item {item:?} has no `_NNNN` suffix; expected <class>_<number>"),
                )
            })?;
            let class_id = class_names.iter().position(|c| c == class).ok_or_else(|| {
                Error::format(
                    &list,
                    &place,
                    format!(
                        "class {class:?} of item {item:?} is not in {} ({} classes)",
                        names_file.display(),
                        class_names.len()
                    ),
                )
            })?;
            if !seen.insert(item.to_string()) {
                return Err(Error::format(
                    &list,
                    &place,
                    format!("item {item:?} is listed twice (in this or the other split)"),
                ));
            }
            let path = item_path(root, class, item);
            if !path.is_file() {
                return Err(Error::format(
                    &list,
                    &place,
                    format!("item {item:?} has no point file {}", path.display()),
                ));
            }
            items.push(CloudItem {
                class_id,
                split,
                name: item.to_string(),
                path,
            });
        }
    }
    Ok(ClassCloudSet {
        root: root.to_path_buf(),
        layout: SetLayout::Resampled {
            prefix: prefix.to_string(),
        },
        class_names,
        items,
    })
}

/// The class names of a shape-name file, in file order. Blank lines are skipped; a name
/// listed twice is an error.
pub fn read_shape_names(path: &Path) -> Result<Vec<String>> {
    let text = read_text(path)?;
    let mut names: Vec<String> = Vec::new();
    for (line, name) in numbered_lines(&text) {
        if name.contains(char::is_whitespace) || name.contains(['/', '\\']) {
            return Err(Error::format(
                path,
                format!("line {line}"),
                format!("class name {name:?} holds a space or a slash; expected a folder name"),
            ));
        }
        if let Some(first) = names.iter().position(|n| n == name) {
            return Err(Error::format(
                path,
                format!("line {line}"),
                format!("class {name:?} is listed twice (first as class {first})"),
            ));
        }
        names.push(name.to_string());
    }
    if names.is_empty() {
        return Err(Error::format(
            path,
            "line 1",
            "no class names; expected one name a line",
        ));
    }
    Ok(names)
}

/// `n` points of the file at `path`: the first `n`, or `n` drawn from `seed`, with the
/// file's normals when it has them. A file with fewer than `n` points is an error.
pub fn load_points(path: &Path, n: usize, selection: Selection, seed: u64) -> Result<PointCloud> {
    let cloud = parse_points(path, &read_text(path)?)?;
    if cloud.len() < n {
        return Err(Error::format(
            path,
            format!("line {}", cloud.len() + 1),
            format!(
                "the file ends after {} points; expected at least {n}",
                cloud.len()
            ),
        ));
    }
    match selection {
        Selection::First => cloud.first(n),
        Selection::Random => cloud.subsample(n, seed),
    }
}

/// Parses a point file: every non-blank line `x,y,z` or `x,y,z,nx,ny,nz`, the same width on
/// every line. `path` is only used in errors.
pub fn parse_points(path: &Path, text: &str) -> Result<PointCloud> {
    let mut points = Vec::new();
    let mut normals = Vec::new();
    let mut width = None;
    for (line, body) in numbered_lines(text) {
        let err = |msg: String| Error::format(path, format!("line {line}"), msg);
        let mut values = [0.0f32; 6];
        let mut count = 0;
        for field in body.split(',') {
            let field = field.trim();
            if count == 6 {
                return Err(err(format!(
                    "more than 6 values; expected x,y,z or x,y,z,nx,ny,nz in {body:?}"
                )));
            }
            let v: f32 = field
                .parse()
                .map_err(|_| err(format!("value {field:?} is not a number")))?;
            if !v.is_finite() {
                return Err(err(format!("value {field:?} is not finite")));
            }
            values[count] = v;
            count += 1;
        }
        if count != 3 && count != 6 {
            return Err(err(format!(
                "{count} values; expected x,y,z or x,y,z,nx,ny,nz"
            )));
        }
        match width {
            None => width = Some(count),
            Some(w) if w != count => {
                return Err(err(format!(
                    "{count} values where the first line has {w}; expected the same on every line"
                )));
            }
            Some(_) => {}
        }
        points.push(Vec3::new(values[0], values[1], values[2]));
        if count == 6 {
            normals.push(Vec3::new(values[3], values[4], values[5]));
        }
    }
    if points.is_empty() {
        return Err(Error::format(
            path,
            "line 1",
            "the file holds no points; expected lines x,y,z,nx,ny,nz",
        ));
    }
    let normals = (width == Some(6)).then_some(normals);
    PointCloud::new(points, normals)
}

/// The non-blank lines of `text`, trimmed, with their 1-based numbers.
fn numbered_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clouds::CloudOptions;
    use std::fs;

    fn write(root: &Path, rel: &str, text: &str) {
        let p = root.join(rel);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, text).unwrap();
    }

    /// Four points around (10, 10, 10) at distances 2 and 4, then a far fifth one.
    const FIVE: &str = "12,10,10,1,0,0\n8,10,10,-1,0,0\n10,14,10,0,1,0\n\
                        10,6,10,0,-1,0\n100,100,100,0,0,1\n";

    fn tree() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        let r = dir.path();
        write(r, "modelnet40_shape_names.txt", "chair\nnight_stand\n\n");
        write(r, "modelnet40_train.txt", "chair_0001\nnight_stand_0001\n");
        write(r, "modelnet40_test.txt", "chair_0002\n");
        write(r, "chair/chair_0001.txt", FIVE);
        write(r, "chair/chair_0002.txt", "1,2,3\n4,5,6\n7,8,9\n-1,-2,-3\n");
        write(r, "night_stand/night_stand_0001.txt", FIVE);
        dir
    }

    #[test]
    fn lists_items_with_classes_from_their_names() {
        let dir = tree();
        let set = ClassCloudSet::open(dir.path()).unwrap();
        assert_eq!(set.class_names, ["chair", "night_stand"]);
        let got: Vec<(usize, Split, &str)> = set
            .items
            .iter()
            .map(|i| (i.class_id, i.split, i.name.as_str()))
            .collect();
        assert_eq!(
            got,
            [
                (0, Split::Train, "chair_0001"),
                (1, Split::Train, "night_stand_0001"),
                (0, Split::Test, "chair_0002"),
            ]
        );
        assert_eq!(
            set.layout,
            SetLayout::Resampled {
                prefix: "modelnet40".into()
            }
        );
    }

    #[test]
    fn first_points_are_taken_and_normalised() {
        let dir = tree();
        let set = open(dir.path(), MODELNET40).unwrap();
        let opts = CloudOptions {
            points: 4,
            normals: true,
            ..Default::default()
        };
        let c = set.load(0, &opts).unwrap();
        // Centroid (10, 10, 10), max norm 4: the far fifth point is not among the first four.
        let want = [
            [0.5, 0.0, 0.0],
            [-0.5, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, -1.0, 0.0],
        ];
        assert_eq!(
            c.points.iter().map(|p| p.to_array()).collect::<Vec<_>>(),
            want
        );
        assert_eq!(c.normals.as_ref().unwrap()[3], Vec3::NEG_Y);
        // A file without normals reads with none, whatever the options ask.
        assert!(set.load(2, &opts).unwrap().normals.is_none());
        // Random selection: 4 distinct points of the 5, in file order, seeded.
        let random = CloudOptions {
            selection: Selection::Random,
            normalize: false,
            ..opts.clone()
        };
        let r = set.load(0, &random).unwrap();
        let all = parse_points(Path::new("x"), FIVE).unwrap();
        let idx: Vec<usize> = r
            .points
            .iter()
            .map(|p| all.points.iter().position(|q| q == p).unwrap())
            .collect();
        assert!(idx.windows(2).all(|w| w[0] < w[1]), "{idx:?}");
        assert_eq!(r, set.load(0, &random).unwrap());
        // Item 1 has the same file but another index, hence another seed; one of the 5
        // possible subsets, so compare over a few seeds rather than one.
        let differs = (0..8).any(|s| {
            let o = CloudOptions {
                seed: s,
                ..random.clone()
            };
            set.load(0, &o).unwrap() != set.load(1, &o).unwrap()
        });
        assert!(differs);
    }

    #[test]
    fn errors_name_the_file_and_line() {
        let check = |edit: &dyn Fn(&Path), wants: &[&str], at_load: bool| {
            let dir = tree();
            edit(dir.path());
            let e = match open(dir.path(), MODELNET40) {
                Err(e) => {
                    assert!(!at_load, "open failed: {e}");
                    e
                }
                Ok(set) => {
                    assert!(at_load, "open succeeded; wanted {wants:?}");
                    let o = CloudOptions {
                        points: 5,
                        ..Default::default()
                    };
                    set.load(0, &o).unwrap_err()
                }
            }
            .to_string();
            assert!(wants.iter().all(|w| e.contains(w)), "{wants:?}: {e}");
        };
        let w = |rel: &'static str, text: &'static str| move |r: &Path| write(r, rel, text);
        check(
            &w("modelnet40_train.txt", "chair_0001\n\nlamp_0001\n"),
            &["modelnet40_train.txt", "line 3", "\"lamp\"", "not in"],
            false,
        );
        check(
            &w("modelnet40_test.txt", "chair0002\n"),
            &["modelnet40_test.txt", "line 1", "suffix"],
            false,
        );
        check(
            &w("modelnet40_test.txt", "chair_0001\n"),
            &["modelnet40_test.txt", "line 1", "twice"],
            false,
        );
        check(
            &w("modelnet40_test.txt", "chair_0009\n"),
            &["modelnet40_test.txt", "chair_0009.txt"],
            false,
        );
        check(
            &w("modelnet40_shape_names.txt", "chair\nlamp\nchair\n"),
            &["modelnet40_shape_names.txt", "line 3", "twice"],
            false,
        );
        check(
            &|r: &Path| fs::remove_file(r.join("modelnet40_test.txt")).unwrap(),
            &["modelnet40_test.txt"],
            false,
        );
        check(
            &w("chair/chair_0001.txt", "1,2,3,0,0,1\n4,5,6,0,0,1\n"),
            &["chair_0001.txt", "line 3", "after 2 points", "at least 5"],
            true,
        );
        check(
            &w("chair/chair_0001.txt", "1,2,3,0,0,1\n4,5,6\n"),
            &["chair_0001.txt", "line 2", "3 values", "first line has 6"],
            true,
        );
        check(
            &w("chair/chair_0001.txt", "1,2,3\n4,x,6\n"),
            &["chair_0001.txt", "line 2", "\"x\"", "not a number"],
            true,
        );
        check(
            &w("chair/chair_0001.txt", "1,2,3\n4,5,inf\n"),
            &["chair_0001.txt", "line 2", "not finite"],
            true,
        );
        check(
            &w("chair/chair_0001.txt", "1,2,3,4\n"),
            &["chair_0001.txt", "line 1", "4 values"],
            true,
        );
        let e = open(
            &tempfile::tempdir().unwrap().path().join("none"),
            MODELNET40,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("modelnet40_shape_names.txt"), "{e}");
    }

    #[test]
    fn unprefixed_shape_names_and_the_modelnet10_prefix() {
        let dir = tempfile::tempdir().unwrap();
        let r = dir.path();
        write(r, "shape_names.txt", "chair\n");
        write(r, "modelnet10_train.txt", "chair_0001\n");
        write(r, "modelnet10_test.txt", "");
        write(r, "chair/chair_0001.txt", FIVE);
        let set = open(r, "modelnet10").unwrap();
        assert_eq!((set.class_count(), set.len()), (1, 1));
    }
}
