//! YCB-Video in its native (PoseCNN / DenseFusion) layout, read into [`AnnotatedFrame`]s.
//!
//! ```text
//! root/data/NNNN/XXXXXX-{color.png, depth.png, label.png, meta.mat, box.txt}   real videos
//! root/data_syn/XXXXXX-{color.png, depth.png, label.png, meta.mat}            synthetic
//! root/image_sets/{train,val,keyframe,...}.txt   frame ids, one a line ("data/0048/000001")
//! root/image_sets/classes.txt                    class names, line i = class id i (1-based)
//! root/models/<class>/points.xyz                 model points, metres, the frame of `poses`
//! ```
//!
//! A frame id is the path of its files without the `-color.png` suffix, relative to the root,
//! as the image sets write it. From `meta.mat`: `cls_indexes` (the frame's class ids, in the
//! order of the pose slices), `poses` (3x4xN `[R|t]` object to camera, t in **metres**),
//! `intrinsic_matrix` and `factor_depth` (depth PNG units per metre, 10000). The label image
//! holds the class id per pixel; a class appears at most once per frame, so `label == id` is
//! the instance's visible mask. `box.txt` (real frames only) gives `name x1 y1 x2 y2`.
//!
//! Poses are read in the frame of `points.xyz` ([`PoseFrame::Points`], what the files say).
//! The YCB meshes of the catalogue are in the original YCB scan frame; with
//! [`PoseFrame::Mesh`] and the offsets of [`super::mesh_offset`] the reader expresses every
//! pose in the mesh frame instead, so real frames and frames rendered from the catalogue agree.
//!
//! The synthetic frames' colour images are RGBA with a transparent background (DenseFusion
//! pastes real backgrounds behind them); the alpha channel is dropped here.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use image::{DynamicImage, GrayImage};

use super::mat::MatFile;
use crate::annotated::{AnnotatedFrame, AnnotatedObject};
use crate::bop::images::{self, DepthMm};
use crate::catalogue::YCBV_OBJECTS;
use crate::error::{Error, Result};
use crate::geometry::{Intrinsics, Pose};

/// Which model frame the poses of [`YcbVideo::frame`] refer to.
#[derive(Debug, Clone, Default, PartialEq)]
pub enum PoseFrame {
    /// The frame of `models/<class>/points.xyz`, as `meta.mat` stores the poses.
    #[default]
    Points,
    /// The catalogue mesh's frame: `pose_mesh = pose_points ∘ offset`, with the offset (mesh
    /// frame to points frame, mm) per class id. A frame holding a class without an offset is
    /// an error, so no pose is silently left in the other frame.
    Mesh(BTreeMap<u32, Pose>),
}

/// What one `meta.mat` says.
#[derive(Debug, Clone, PartialEq)]
pub struct YcbMeta {
    /// Class ids (1-based, into the class list), one per object, in the order of `poses`.
    pub cls_indexes: Vec<u32>,
    /// Object to camera, in the `points.xyz` frame, translation converted to **mm**.
    pub poses: Vec<Pose>,
    /// `intrinsic_matrix`, row-major.
    pub k_row_major: [f64; 9],
    /// Depth PNG units per metre (10000: one unit is 0.1 mm).
    pub factor_depth: f64,
}

impl YcbMeta {
    /// Reads `meta.mat`; a missing or misshapen field is an error naming the file and field.
    pub fn read(path: &Path) -> Result<YcbMeta> {
        let mat = MatFile::open(path)?;
        let cls_indexes = mat
            .vector("cls_indexes")?
            .iter()
            .map(|&v| {
                if v >= 1.0 && v.fract() == 0.0 && v <= f64::from(u32::MAX) {
                    Ok(v as u32)
                } else {
                    Err(mat.err(
                        "cls_indexes",
                        format!("expected positive whole class ids, found {v}"),
                    ))
                }
            })
            .collect::<Result<Vec<_>>>()?;
        let stack = mat.matrix_stack("poses", 3, 4)?;
        if stack.len() != cls_indexes.len() {
            return Err(mat.err(
                "poses",
                format!(
                    "{} poses for {} entries of cls_indexes; expected one pose per class",
                    stack.len(),
                    cls_indexes.len()
                ),
            ));
        }
        let poses = stack
            .iter()
            .map(|m| {
                let r = DMat3::from_cols_array_2d(&[
                    [m[0][0], m[1][0], m[2][0]],
                    [m[0][1], m[1][1], m[2][1]],
                    [m[0][2], m[1][2], m[2][2]],
                ]);
                Pose::new(r, DVec3::new(m[0][3], m[1][3], m[2][3]) * 1000.0)
            })
            .collect();
        let k = mat.matrix("intrinsic_matrix", 3, 3)?;
        let k_row_major = [
            k[0][0], k[0][1], k[0][2], k[1][0], k[1][1], k[1][2], k[2][0], k[2][1], k[2][2],
        ];
        let factor_depth = mat.scalar("factor_depth")?;
        if !(factor_depth.is_finite() && factor_depth > 0.0) {
            return Err(mat.err(
                "factor_depth",
                format!(
                    "expected a positive number of depth units per metre, found {factor_depth}"
                ),
            ));
        }
        Ok(YcbMeta {
            cls_indexes,
            poses,
            k_row_major,
            factor_depth,
        })
    }
}

/// A YCB-Video dataset root in the native layout; see the module documentation.
#[derive(Debug, Clone)]
pub struct YcbVideo {
    root: PathBuf,
    /// Class names, index + 1 = class id.
    classes: Vec<String>,
    pose_frame: PoseFrame,
}

impl YcbVideo {
    /// Opens `root`. Class names come from `image_sets/classes.txt` (or `classes.txt`) when
    /// present, otherwise they are the 21 YCB-Video names of [`YCBV_OBJECTS`].
    pub fn open(root: &Path) -> Result<YcbVideo> {
        if !root.is_dir() {
            return Err(Error::io(
                root,
                std::io::Error::new(std::io::ErrorKind::NotFound, "no such dataset folder"),
            ));
        }
        let candidates = [
            root.join("image_sets/classes.txt"),
            root.join("classes.txt"),
        ];
        let classes = match candidates.iter().find(|p| p.is_file()) {
            Some(path) => {
                let names: Vec<String> = crate::io::read_text(path)?
                    .lines()
                    .map(str::trim)
                    .filter(|l| !l.is_empty())
                    .map(str::to_string)
                    .collect();
                if names.is_empty() {
                    return Err(Error::format(
                        path,
                        "line 1",
                        "no class names; expected one name a line",
                    ));
                }
                names
            }
            None => YCBV_OBJECTS.iter().map(|s| s.to_string()).collect(),
        };
        Ok(YcbVideo {
            root: root.to_path_buf(),
            classes,
            pose_frame: PoseFrame::Points,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Class names; index + 1 is the class id.
    pub fn classes(&self) -> &[String] {
        &self.classes
    }

    pub fn class_name(&self, id: u32) -> Option<&str> {
        let i = usize::try_from(id).ok()?.checked_sub(1)?;
        self.classes.get(i).map(String::as_str)
    }

    pub fn class_id(&self, name: &str) -> Option<u32> {
        let i = self.classes.iter().position(|n| n == name)?;
        u32::try_from(i + 1).ok()
    }

    /// The frame the poses of [`YcbVideo::frame`] are expressed in.
    pub fn pose_frame(&self) -> &PoseFrame {
        &self.pose_frame
    }

    /// Reads poses in `frame` from now on.
    pub fn with_pose_frame(mut self, frame: PoseFrame) -> YcbVideo {
        self.pose_frame = frame;
        self
    }

    /// The frame ids of `image_sets/<image_set>.txt` (`image_set` with or without `.txt`),
    /// in file order.
    pub fn list(&self, image_set: &str) -> Result<Vec<String>> {
        let name = image_set.strip_suffix(".txt").unwrap_or(image_set);
        let path = self.root.join("image_sets").join(format!("{name}.txt"));
        let text = crate::io::read_text(&path)?;
        let mut ids = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let id = line.trim();
            if id.is_empty() {
                continue;
            }
            check_id(id).map_err(|m| Error::format(&path, format!("line {}", i + 1), m))?;
            ids.push(id.to_string());
        }
        Ok(ids)
    }

    /// The ids of the frames in the folder `sub` of the root (`"data/0000"`, `"data_syn"`):
    /// every `XXXXXX-meta.mat` there, sorted.
    pub fn ids_in(&self, sub: &str) -> Result<Vec<String>> {
        check_id(sub).map_err(Error::Invalid)?;
        let dir = self.root.join(sub);
        let rd = std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))?;
        let mut ids = Vec::new();
        for entry in rd {
            let entry = entry.map_err(|e| Error::io(&dir, e))?;
            if let Some(stem) = entry
                .file_name()
                .to_str()
                .and_then(|n| n.strip_suffix("-meta.mat"))
            {
                ids.push(format!("{}/{stem}", sub.trim_end_matches('/')));
            }
        }
        ids.sort();
        Ok(ids)
    }

    /// `root/<id>-<suffix>`.
    pub fn file(&self, id: &str, suffix: &str) -> PathBuf {
        self.root.join(format!("{id}-{suffix}"))
    }

    /// The frame's `meta.mat`.
    pub fn meta(&self, id: &str) -> Result<YcbMeta> {
        check_id(id).map_err(Error::Invalid)?;
        YcbMeta::read(&self.file(id, "meta.mat"))
    }

    /// Frame `id` with all its objects: colour, depth in mm, intrinsics from `meta.mat`,
    /// one object per `cls_indexes` entry with its pose (in [`YcbVideo::pose_frame`]), its
    /// visible mask from the label image and its box from `box.txt` when there is one.
    pub fn frame(&self, id: &str) -> Result<AnnotatedFrame> {
        let meta = self.meta(id)?;
        let color_path = self.file(id, "color.png");
        let rgb = images::read_rgb(&color_path, None)?;
        let (w, h) = rgb.dimensions();
        let meta_path = self.file(id, "meta.mat");
        let intrinsics = Intrinsics::from_k_row_major(meta.k_row_major, w, h).ok_or_else(|| {
            Error::format(
                &meta_path,
                "field \"intrinsic_matrix\"",
                format!(
                    "expected a pinhole matrix [fx 0 cx; 0 fy cy; 0 0 1], found {:?}",
                    meta.k_row_major
                ),
            )
        })?;
        let depth_mm = read_depth(&self.file(id, "depth.png"), meta.factor_depth, (w, h))?;
        let label = read_label(&self.file(id, "label.png"), (w, h))?;
        let boxes = self.read_boxes(&self.file(id, "box.txt"))?;
        let mut objects = Vec::with_capacity(meta.cls_indexes.len());
        for (&cls, pose_points) in meta.cls_indexes.iter().zip(&meta.poses) {
            let Some(name) = self.class_name(cls) else {
                return Err(Error::format(
                    &meta_path,
                    "field \"cls_indexes\"",
                    format!(
                        "class id {cls} is not in the class list (1..={})",
                        self.classes.len()
                    ),
                ));
            };
            let pose = match &self.pose_frame {
                PoseFrame::Points => *pose_points,
                PoseFrame::Mesh(offsets) => match offsets.get(&cls) {
                    Some(offset) => pose_points.compose(offset),
                    None => {
                        return Err(Error::Invalid(format!(
                            "{}: class {cls} ({name}) has no mesh offset; poses were asked for \
                             in the mesh frame",
                            meta_path.display()
                        )));
                    }
                },
            };
            let raw = label
                .as_raw()
                .iter()
                .map(|&v| if u32::from(v) == cls { 255 } else { 0 });
            let mask_visib =
                GrayImage::from_raw(w, h, raw.collect()).expect("same size as the label image");
            objects.push(AnnotatedObject {
                obj_id: cls,
                pose,
                mask_visib,
                bbox_xywh: boxes.get(name).copied(),
            });
        }
        let frame = AnnotatedFrame {
            source: self.root.join(id).display().to_string(),
            rgb,
            depth_mm,
            intrinsics,
            objects,
        };
        frame.validate()?;
        Ok(frame)
    }

    /// `models/<class_dir>/points.xyz` in **millimetres** (the file is in metres).
    pub fn points_xyz(&self, class_dir: &str) -> Result<Vec<DVec3>> {
        check_id(class_dir).map_err(Error::Invalid)?;
        read_points_xyz_mm(&self.root.join("models").join(class_dir).join("points.xyz"))
    }

    /// [`YcbVideo::points_xyz`] of class `id`.
    pub fn points_xyz_of(&self, id: u32) -> Result<Vec<DVec3>> {
        let name = self.class_name(id).ok_or_else(|| {
            Error::Invalid(format!(
                "class id {id} is not in the class list (1..={})",
                self.classes.len()
            ))
        })?;
        self.points_xyz(name)
    }

    /// `box.txt` as `[x, y, w, h]` pixel boxes by class name (the smallest whole-pixel box
    /// holding the file's `x1 y1 x2 y2`); empty when the file is absent.
    fn read_boxes(&self, path: &Path) -> Result<BTreeMap<String, [i32; 4]>> {
        let mut out = BTreeMap::new();
        if !path.is_file() {
            return Ok(out);
        }
        for (i, line) in crate::io::read_text(path)?.lines().enumerate() {
            let fields: Vec<&str> = line.split_whitespace().collect();
            if fields.is_empty() {
                continue;
            }
            let bad = |m: String| Error::format(path, format!("line {}", i + 1), m);
            let [name, rest @ ..] = fields.as_slice() else {
                unreachable!("fields is not empty")
            };
            let c: Vec<f64> = rest
                .iter()
                .map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .filter(|c: &Vec<f64>| c.len() == 4)
                .ok_or_else(|| bad(format!("expected `name x1 y1 x2 y2`, found {line:?}")))?;
            let (x, y) = (c[0].floor(), c[1].floor());
            let (x2, y2) = (c[2].ceil(), c[3].ceil());
            if x2 < x || y2 < y {
                return Err(bad(format!("x2 < x1 or y2 < y1 in {line:?}")));
            }
            out.insert(
                name.to_string(),
                [x as i32, y as i32, (x2 - x) as i32, (y2 - y) as i32],
            );
        }
        Ok(out)
    }
}

/// Rejects ids that would leave the dataset root (absolute, `..`) or are empty.
fn check_id(id: &str) -> std::result::Result<(), String> {
    let p = Path::new(id);
    let escapes = p.is_absolute()
        || p.components()
            .any(|c| !matches!(c, std::path::Component::Normal(_)));
    if id.is_empty() || escapes {
        Err(format!(
            "{id:?} is not a frame id relative to the dataset root (like \"data/0048/000001\")"
        ))
    } else {
        Ok(())
    }
}

/// A YCB-Video depth PNG (16-bit, `factor_depth` units per metre) in millimetres.
fn read_depth(path: &Path, factor_depth: f64, size: (u32, u32)) -> Result<DepthMm> {
    // Read as raw units (exact in f32), then scaled in f64 so the only rounding is the final
    // one to f32.
    let mut depth = images::read_depth_mm(path, 1.0, None)?;
    images::check_size(path, depth.dimensions(), Some(size), "the colour image")?;
    let mm_per_unit = 1000.0 / factor_depth;
    for v in depth.iter_mut() {
        *v = (f64::from(*v) * mm_per_unit) as f32;
    }
    Ok(depth)
}

/// The 8-bit label image (class id per pixel, 0 = background).
fn read_label(path: &Path, size: (u32, u32)) -> Result<GrayImage> {
    let bytes = crate::io::read_bytes(path)?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| Error::format(path, "image data", e.to_string()))?;
    let DynamicImage::ImageLuma8(label) = img else {
        return Err(Error::format(
            path,
            "colour type",
            format!(
                "expected an 8-bit greyscale label image (class id per pixel), found {:?}",
                img.color()
            ),
        ));
    };
    images::check_size(path, label.dimensions(), Some(size), "the colour image")?;
    Ok(label)
}

/// A `points.xyz` file (`x y z` in metres a line) in millimetres.
pub fn read_points_xyz_mm(path: &Path) -> Result<Vec<DVec3>> {
    let text = crate::io::read_text(path)?;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Option<Vec<f64>> = line
            .split_whitespace()
            .map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect();
        match v.as_deref() {
            Some(&[x, y, z]) => out.push(DVec3::new(x, y, z) * 1000.0),
            _ => {
                return Err(Error::format(
                    path,
                    format!("line {}", i + 1),
                    format!("expected three numbers `x y z` (metres), found {line:?}"),
                ));
            }
        }
    }
    if out.is_empty() {
        return Err(Error::format(
            path,
            "line 1",
            "no points; expected `x y z` lines",
        ));
    }
    Ok(out)
}
