//! DenseFusion's `Linemod_preprocessed` layout, read into [`AnnotatedFrame`]s.
//!
//! ```text
//! root/data/NN/rgb/NNNN.png     8-bit colour
//! root/data/NN/depth/NNNN.png   16-bit depth, mm (times info.yml's depth_scale, 1.0)
//! root/data/NN/mask/NNNN.png    the object's mask, 255 = object (often 3-channel)
//! root/data/NN/gt.yml           frame -> [{cam_R_m2c: 9 row-major, cam_t_m2c: mm,
//!                                          obj_bb: [x, y, w, h] px, obj_id}, ...]
//! root/data/NN/info.yml         frame -> {cam_K: 9 row-major, depth_scale} (optional)
//! root/data/NN/{train,test}.txt frame numbers, one a line
//! root/segnet_results/NN_label/NNNN_label.png   SegNet's predicted mask (255 = object)
//! ```
//!
//! `NN` is the LineMod object id (01..15), which is also the BOP `lm` id. A frame yields the
//! one instance of the folder's object: benchvise (02) frames list several objects in
//! `gt.yml`, but only the folder's object has a mask, and DenseFusion's loader picks
//! `obj_id == NN` the same way. Mask pixels count as object where every channel is 255, as
//! DenseFusion tests them (`masked_equal(mask, [255, 255, 255])`).
//!
//! With [`MaskSource::SegNet`] the mask comes from `segnet_results` (the masks DenseFusion's
//! LineMod evaluation uses) and the box is left to the mask (`bbox_xywh = None`), so no
//! ground truth reaches an evaluation. Intrinsics are `info.yml`'s `cam_K` where the file
//! exists, otherwise the LineMod camera ([`Intrinsics::LINEMOD`]), which is what DenseFusion
//! hard-codes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{DynamicImage, GrayImage};
use serde::Deserialize;

use crate::annotated::{AnnotatedFrame, AnnotatedObject};
use crate::bop::images::{self, DepthMm};
use crate::error::{Error, Result};
use crate::geometry::{Intrinsics, Pose};

/// Where a frame's object mask comes from.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum MaskSource {
    /// `data/NN/mask/NNNN.png`, the ground truth.
    #[default]
    GroundTruth,
    /// `segnet_results/NN_label/NNNN_label.png`, DenseFusion's evaluation masks.
    SegNet,
}

/// One `gt.yml` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinemodGt {
    pub obj_id: u32,
    /// Model to camera, translation in mm.
    pub pose: Pose,
    /// `obj_bb`: `[x, y, w, h]` pixels.
    pub obj_bb: [i32; 4],
}

/// One `info.yml` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinemodInfo {
    pub cam_k_row_major: [f64; 9],
    /// Millimetres per depth PNG unit.
    pub depth_scale: f64,
}

/// A `Linemod_preprocessed` root (the folder holding `data/`).
#[derive(Debug, Clone)]
pub struct LinemodPreprocessed {
    root: PathBuf,
}

/// One object folder `data/NN` with its `gt.yml` (and `info.yml`) parsed once.
#[derive(Debug, Clone)]
pub struct LinemodObject {
    root: PathBuf,
    obj_id: u32,
    gt: BTreeMap<u32, Vec<LinemodGt>>,
    info: Option<BTreeMap<u32, LinemodInfo>>,
}

impl LinemodPreprocessed {
    /// Opens `root`; it must hold a `data/` folder.
    pub fn open(root: &Path) -> Result<LinemodPreprocessed> {
        let data = root.join("data");
        if !data.is_dir() {
            return Err(Error::io(
                &data,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no data/ folder; expected a Linemod_preprocessed root",
                ),
            ));
        }
        Ok(LinemodPreprocessed {
            root: root.to_path_buf(),
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The object ids with a `data/NN` folder, sorted.
    pub fn objects(&self) -> Result<Vec<u32>> {
        let data = self.root.join("data");
        let rd = std::fs::read_dir(&data).map_err(|e| Error::io(&data, e))?;
        let mut ids = Vec::new();
        for entry in rd {
            let entry = entry.map_err(|e| Error::io(&data, e))?;
            let name = entry.file_name();
            let Some(name) = name.to_str() else { continue };
            if entry.path().is_dir()
                && name.len() == 2
                && let Ok(id) = name.parse::<u32>()
            {
                ids.push(id);
            }
        }
        ids.sort_unstable();
        Ok(ids)
    }

    /// Object `obj_id`'s folder, with `gt.yml` (required) and `info.yml` (optional) read.
    pub fn object(&self, obj_id: u32) -> Result<LinemodObject> {
        let dir = self.root.join("data").join(format!("{obj_id:02}"));
        let gt = read_gt_yml(&dir.join("gt.yml"))?;
        let info_path = dir.join("info.yml");
        let info = if info_path.is_file() {
            Some(read_info_yml(&info_path)?)
        } else {
            None
        };
        Ok(LinemodObject {
            root: self.root.clone(),
            obj_id,
            gt,
            info,
        })
    }
}

impl LinemodObject {
    pub fn obj_id(&self) -> u32 {
        self.obj_id
    }

    /// `root/data/NN`.
    pub fn dir(&self) -> PathBuf {
        self.root.join("data").join(format!("{:02}", self.obj_id))
    }

    /// All of `gt.yml`, by frame number.
    pub fn gt(&self) -> &BTreeMap<u32, Vec<LinemodGt>> {
        &self.gt
    }

    /// `info.yml` by frame number, when the folder has one.
    pub fn info(&self) -> Option<&BTreeMap<u32, LinemodInfo>> {
        self.info.as_ref()
    }

    /// The frame numbers of `<split>.txt` (`"train"`, `"test"`), in file order.
    pub fn list(&self, split: &str) -> Result<Vec<u32>> {
        let name = split.strip_suffix(".txt").unwrap_or(split);
        let path = self.dir().join(format!("{name}.txt"));
        let mut out = Vec::new();
        for (i, line) in crate::io::read_text(&path)?.lines().enumerate() {
            let s = line.trim();
            if s.is_empty() {
                continue;
            }
            let n = s.parse::<u32>().map_err(|_| {
                Error::format(
                    &path,
                    format!("line {}", i + 1),
                    format!("expected a frame number like 0004, found {s:?}"),
                )
            })?;
            out.push(n);
        }
        Ok(out)
    }

    /// `rgb/`, `depth/`, `mask/` file of frame `index`.
    pub fn image_path(&self, kind: &str, index: u32) -> PathBuf {
        self.dir().join(kind).join(format!("{index:04}.png"))
    }

    /// The SegNet mask file of frame `index`.
    pub fn segnet_path(&self, index: u32) -> PathBuf {
        self.root
            .join("segnet_results")
            .join(format!("{:02}_label", self.obj_id))
            .join(format!("{index:04}_label.png"))
    }

    /// Frame `index` with the folder's object; see the module documentation.
    pub fn frame(&self, index: u32, mask: MaskSource) -> Result<AnnotatedFrame> {
        let gt_path = self.dir().join("gt.yml");
        let entries = self.gt.get(&index).ok_or_else(|| {
            Error::format(
                &gt_path,
                format!("frame {index}"),
                "missing; the frame has no ground truth",
            )
        })?;
        let gt = entries
            .iter()
            .find(|g| g.obj_id == self.obj_id)
            .ok_or_else(|| {
                Error::format(
                    &gt_path,
                    format!("frame {index}, field \"obj_id\""),
                    format!(
                        "no entry has obj_id {} (the folder's object); found {:?}",
                        self.obj_id,
                        entries.iter().map(|g| g.obj_id).collect::<Vec<_>>()
                    ),
                )
            })?;
        let (k, depth_scale) = match &self.info {
            Some(info) => {
                let i = info.get(&index).ok_or_else(|| {
                    Error::format(
                        self.dir().join("info.yml"),
                        format!("frame {index}"),
                        "missing; expected a cam_K and depth_scale for every frame",
                    )
                })?;
                (Some(i.cam_k_row_major), i.depth_scale)
            }
            None => (None, 1.0),
        };
        let rgb = images::read_rgb(&self.image_path("rgb", index), None)?;
        let (w, h) = rgb.dimensions();
        let intrinsics = match k {
            Some(k) => Intrinsics::from_k_row_major(k, w, h).ok_or_else(|| {
                Error::format(
                    self.dir().join("info.yml"),
                    format!("frame {index}, field \"cam_K\""),
                    format!("expected a pinhole matrix, found {k:?}"),
                )
            })?,
            None => Intrinsics {
                width: w,
                height: h,
                ..Intrinsics::LINEMOD
            },
        };
        let depth_path = self.image_path("depth", index);
        let depth_mm: DepthMm = images::read_depth_mm(&depth_path, depth_scale, Some((w, h)))?;
        let (mask_path, bbox) = match mask {
            MaskSource::GroundTruth => (self.image_path("mask", index), Some(gt.obj_bb)),
            MaskSource::SegNet => (self.segnet_path(index), None),
        };
        let mask_visib = read_white_mask(&mask_path, (w, h))?;
        let frame = AnnotatedFrame {
            source: format!("{}/{index:04}", self.dir().display()),
            rgb,
            depth_mm,
            intrinsics,
            objects: vec![AnnotatedObject {
                obj_id: self.obj_id,
                pose: gt.pose,
                mask_visib,
                bbox_xywh: bbox,
            }],
        };
        frame.validate()?;
        Ok(frame)
    }
}

/// A mask PNG (grey, grey+alpha, RGB or RGBA, 8-bit) as 0/255: object where every colour
/// channel is 255.
fn read_white_mask(path: &Path, size: (u32, u32)) -> Result<GrayImage> {
    let bytes = crate::io::read_bytes(path)?;
    let img = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| Error::format(path, "image data", e.to_string()))?;
    images::check_size(
        path,
        (img.width(), img.height()),
        Some(size),
        "the colour image",
    )?;
    let (w, h) = size;
    let white = |all: bool| if all { 255u8 } else { 0 };
    let raw: Vec<u8> = match img {
        DynamicImage::ImageLuma8(m) => m.as_raw().iter().map(|&v| white(v == 255)).collect(),
        DynamicImage::ImageLumaA8(m) => m.pixels().map(|p| white(p.0[0] == 255)).collect(),
        DynamicImage::ImageRgb8(m) => m.pixels().map(|p| white(p.0 == [255; 3])).collect(),
        DynamicImage::ImageRgba8(m) => m.pixels().map(|p| white(p.0[..3] == [255; 3])).collect(),
        other => {
            return Err(Error::format(
                path,
                "colour type",
                format!(
                    "expected an 8-bit mask (255 = object), found {:?}",
                    other.color()
                ),
            ));
        }
    };
    Ok(GrayImage::from_raw(w, h, raw).expect("one value per pixel"))
}

/// A `gt.yml` entry as written; every field optional so a missing one is reported by name.
#[derive(Deserialize)]
#[allow(non_snake_case)]
struct RawGt {
    cam_R_m2c: Option<Vec<f64>>,
    cam_t_m2c: Option<Vec<f64>>,
    obj_bb: Option<Vec<f64>>,
    obj_id: Option<u32>,
}

#[derive(Deserialize)]
#[allow(non_snake_case)]
struct RawInfo {
    cam_K: Option<Vec<f64>>,
    depth_scale: Option<f64>,
}

fn parse_yaml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::io::read_text(path)?;
    serde_saphyr::from_str(&text).map_err(|e| {
        let place = match e.location() {
            Some(l) => format!("line {}, column {}", l.line(), l.column()),
            None => "document".to_string(),
        };
        Error::format(path, place, e.to_string())
    })
}

/// `field` of an entry as exactly `N` numbers.
fn fixed<const N: usize>(
    path: &Path,
    place: &str,
    field: &str,
    value: Option<Vec<f64>>,
) -> Result<[f64; N]> {
    let v = value.ok_or_else(|| {
        Error::format(
            path,
            format!("{place}, field \"{field}\""),
            format!("missing; expected a list of {N} numbers"),
        )
    })?;
    let n = v.len();
    <[f64; N]>::try_from(v).map_err(|_| {
        Error::format(
            path,
            format!("{place}, field \"{field}\""),
            format!("expected {N} numbers, found {n}"),
        )
    })
}

/// Reads a `gt.yml`: frame number -> its entries.
pub fn read_gt_yml(path: &Path) -> Result<BTreeMap<u32, Vec<LinemodGt>>> {
    let raw: BTreeMap<u32, Vec<RawGt>> = parse_yaml(path)?;
    let mut out = BTreeMap::new();
    for (frame, entries) in raw {
        let mut list = Vec::with_capacity(entries.len());
        for (i, e) in entries.into_iter().enumerate() {
            let place = format!("frame {frame}, entry {i}");
            let r = fixed::<9>(path, &place, "cam_R_m2c", e.cam_R_m2c)?;
            let t = fixed::<3>(path, &place, "cam_t_m2c", e.cam_t_m2c)?;
            let bb = fixed::<4>(path, &place, "obj_bb", e.obj_bb)?;
            let obj_id = e.obj_id.ok_or_else(|| {
                Error::format(
                    path,
                    format!("{place}, field \"obj_id\""),
                    "missing; expected the LineMod object id",
                )
            })?;
            list.push(LinemodGt {
                obj_id,
                pose: Pose::from_row_major(r, t),
                obj_bb: bb.map(|v| v.round() as i32),
            });
        }
        out.insert(frame, list);
    }
    Ok(out)
}

/// Reads an `info.yml`: frame number -> camera.
pub fn read_info_yml(path: &Path) -> Result<BTreeMap<u32, LinemodInfo>> {
    let raw: BTreeMap<u32, RawInfo> = parse_yaml(path)?;
    let mut out = BTreeMap::new();
    for (frame, e) in raw {
        let place = format!("frame {frame}");
        let k = fixed::<9>(path, &place, "cam_K", e.cam_K)?;
        let depth_scale = e.depth_scale.unwrap_or(1.0);
        if !(depth_scale.is_finite() && depth_scale > 0.0) {
            return Err(Error::format(
                path,
                format!("{place}, field \"depth_scale\""),
                format!("expected a positive number of mm per unit, found {depth_scale}"),
            ));
        }
        out.insert(
            frame,
            LinemodInfo {
                cam_k_row_major: k,
                depth_scale,
            },
        );
    }
    Ok(out)
}
