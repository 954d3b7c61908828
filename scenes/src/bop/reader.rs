//! Reading a BOP dataset: the root (`camera.json`, split folders), a split (its scenes) and a
//! scene (its three JSON files and image files), as bop_toolkit reads them.
//!
//! A scene's JSON files are read whole when the scene is opened; images are decoded on demand.
//! `scene_gt_info.json` is optional (some splits ship without it). When the dataset's
//! `camera.json` is known, every image's size is checked against it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};

use super::camera::{CameraEntry, DatasetCamera, read_scene_camera};
use super::gt::{GtEntry, read_scene_gt};
use super::gt_info::{GtInfo, read_scene_gt_info};
use super::images::{self, DepthMm};
use super::layout;
use crate::error::{Error, Result};

fn list_dir(dir: &Path) -> Result<Vec<(String, bool)>> {
    let rd = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
    let mut out = Vec::new();
    for entry in rd {
        let entry = entry.map_err(|e| Error::io(dir, e))?;
        let is_dir = entry.path().is_dir();
        if let Some(name) = entry.file_name().to_str() {
            out.push((name.to_string(), is_dir));
        }
    }
    Ok(out)
}

/// A dataset root: `camera.json` plus split folders (`train_pbr`, `test`, ...).
#[derive(Debug, Clone)]
pub struct BopDataset {
    root: PathBuf,
    camera: DatasetCamera,
}

impl BopDataset {
    /// Opens a dataset root; its `camera.json` must exist.
    pub fn open(root: &Path) -> Result<Self> {
        let camera = DatasetCamera::read(&root.join(layout::CAMERA_JSON))?;
        Ok(BopDataset {
            root: root.to_path_buf(),
            camera,
        })
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn camera(&self) -> &DatasetCamera {
        &self.camera
    }

    /// Names of the sub-folders holding at least one scene folder (`000000`, ...), sorted.
    /// `models*` folders are never splits.
    pub fn split_names(&self) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for (name, is_dir) in list_dir(&self.root)? {
            if !is_dir || name.starts_with("models") {
                continue;
            }
            let dir = self.root.join(&name);
            let has_scene = list_dir(&dir)?
                .iter()
                .any(|(n, d)| *d && layout::parse_scene_dir_name(n).is_some());
            if has_scene {
                out.push(name);
            }
        }
        out.sort();
        Ok(out)
    }

    /// Opens split `name` with this dataset's camera.
    pub fn split(&self, name: &str) -> Result<BopSplit> {
        BopSplit::with_camera(&self.root.join(name), Some(self.camera))
    }
}

/// One split folder (`DATASET/test`, `out/train_pbr`, ...).
#[derive(Debug, Clone)]
pub struct BopSplit {
    dir: PathBuf,
    camera: Option<DatasetCamera>,
}

impl BopSplit {
    /// Opens a split folder, reading `../camera.json` if present (for image-size checks).
    pub fn open(dir: &Path) -> Result<Self> {
        let cam_path = dir.parent().map(|p| p.join(layout::CAMERA_JSON));
        let camera = match cam_path {
            Some(p) if p.is_file() => Some(DatasetCamera::read(&p)?),
            _ => None,
        };
        Self::with_camera(dir, camera)
    }

    /// Opens a split folder with a known camera (or none: no image-size checks).
    pub fn with_camera(dir: &Path, camera: Option<DatasetCamera>) -> Result<Self> {
        if !dir.is_dir() {
            return Err(Error::format(
                dir,
                "split",
                "not a folder; expected a BOP split folder holding scene folders such as 000000",
            ));
        }
        Ok(BopSplit {
            dir: dir.to_path_buf(),
            camera,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn camera(&self) -> Option<&DatasetCamera> {
        self.camera.as_ref()
    }

    /// The scene ids present (folders named by 6+ digits), ascending.
    pub fn scene_ids(&self) -> Result<Vec<u32>> {
        let mut ids: Vec<u32> = list_dir(&self.dir)?
            .into_iter()
            .filter(|(_, d)| *d)
            .filter_map(|(n, _)| layout::parse_scene_dir_name(&n))
            .collect();
        ids.sort_unstable();
        Ok(ids)
    }

    /// Reads scene `scene_id`'s JSON files.
    pub fn scene(&self, scene_id: u32) -> Result<BopScene> {
        BopScene::open(
            &layout::scene_dir(&self.dir, scene_id),
            scene_id,
            self.camera.map(|c| (c.width, c.height)),
        )
    }
}

/// One scene: its annotations in memory, its images on demand.
#[derive(Debug, Clone)]
pub struct BopScene {
    dir: PathBuf,
    scene_id: u32,
    image_size: Option<(u32, u32)>,
    camera: BTreeMap<u32, CameraEntry>,
    gt: BTreeMap<u32, Vec<GtEntry>>,
    gt_info: Option<BTreeMap<u32, Vec<GtInfo>>>,
}

impl BopScene {
    /// Reads the scene folder's JSON files; `image_size` (width, height) is checked against
    /// every image loaded later.
    ///
    /// Consistency rules: every image in `scene_gt.json` (and `scene_gt_info.json`) must have a
    /// camera entry, and a `scene_gt_info` list must be as long as the `scene_gt` list.
    pub fn open(dir: &Path, scene_id: u32, image_size: Option<(u32, u32)>) -> Result<Self> {
        if !dir.is_dir() {
            return Err(Error::format(
                dir,
                "scene",
                "not a folder; expected a BOP scene folder",
            ));
        }
        let cam_path = dir.join(layout::SCENE_CAMERA_JSON);
        let gt_path = dir.join(layout::SCENE_GT_JSON);
        let info_path = dir.join(layout::SCENE_GT_INFO_JSON);
        let camera = read_scene_camera(&cam_path)?;
        let gt = read_scene_gt(&gt_path)?;
        let gt_info = if info_path.exists() {
            Some(read_scene_gt_info(&info_path)?)
        } else {
            None
        };
        if let Some(id) = gt.keys().find(|id| !camera.contains_key(id)) {
            return Err(Error::format(
                &gt_path,
                format!("image \"{id}\""),
                format!("has no entry in {}", layout::SCENE_CAMERA_JSON),
            ));
        }
        if let Some(info) = &gt_info {
            for (id, entries) in info {
                let n_gt = gt.get(id).map_or(0, Vec::len);
                if entries.len() != n_gt {
                    return Err(Error::format(
                        &info_path,
                        format!("image \"{id}\""),
                        format!(
                            "expected {n_gt} entries (as in {}), found {}",
                            layout::SCENE_GT_JSON,
                            entries.len()
                        ),
                    ));
                }
            }
        }
        Ok(BopScene {
            dir: dir.to_path_buf(),
            scene_id,
            image_size,
            camera,
            gt,
            gt_info,
        })
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn scene_id(&self) -> u32 {
        self.scene_id
    }

    /// The image ids of `scene_camera.json`, ascending.
    pub fn image_ids(&self) -> Vec<u32> {
        self.camera.keys().copied().collect()
    }

    pub fn cameras(&self) -> &BTreeMap<u32, CameraEntry> {
        &self.camera
    }

    pub fn gts(&self) -> &BTreeMap<u32, Vec<GtEntry>> {
        &self.gt
    }

    pub fn gt_infos(&self) -> Option<&BTreeMap<u32, Vec<GtInfo>>> {
        self.gt_info.as_ref()
    }

    pub fn camera(&self, im_id: u32) -> Option<&CameraEntry> {
        self.camera.get(&im_id)
    }

    /// The instances annotated in `im_id` (empty if the image has none).
    pub fn gt(&self, im_id: u32) -> &[GtEntry] {
        self.gt.get(&im_id).map_or(&[], Vec::as_slice)
    }

    /// The gt_info entries of `im_id`, when the scene has `scene_gt_info.json` with this image.
    pub fn gt_info(&self, im_id: u32) -> Option<&[GtInfo]> {
        self.gt_info.as_ref()?.get(&im_id).map(Vec::as_slice)
    }

    /// `rgb/NNNNNN.png` or `.jpg`, whichever exists (PNG first).
    pub fn rgb_path(&self, im_id: u32) -> Result<PathBuf> {
        let png = layout::rgb_path(&self.dir, im_id, "png");
        if png.is_file() {
            return Ok(png);
        }
        let jpg = layout::rgb_path(&self.dir, im_id, "jpg");
        if jpg.is_file() {
            return Ok(jpg);
        }
        Err(Error::io(
            png.with_extension("{png,jpg}"),
            std::io::Error::new(std::io::ErrorKind::NotFound, "no RGB image (png or jpg)"),
        ))
    }

    pub fn load_rgb(&self, im_id: u32) -> Result<RgbImage> {
        images::read_rgb(&self.rgb_path(im_id)?, self.image_size)
    }

    /// Depth in millimetres, scaled by the image's own `depth_scale`.
    pub fn load_depth_mm(&self, im_id: u32) -> Result<DepthMm> {
        let cam = self.camera.get(&im_id).ok_or_else(|| {
            Error::format(
                self.dir.join(layout::SCENE_CAMERA_JSON),
                format!("image \"{im_id}\""),
                "missing; its depth_scale is needed to read the depth image",
            )
        })?;
        images::read_depth_mm(
            &layout::depth_path(&self.dir, im_id),
            cam.depth_scale,
            self.image_size,
        )
    }

    /// The full silhouette mask of instance `gt_id` (0 or 255).
    pub fn load_mask(&self, im_id: u32, gt_id: usize) -> Result<GrayImage> {
        images::read_mask(&layout::mask_path(&self.dir, im_id, gt_id), self.image_size)
    }

    /// The visible mask of instance `gt_id` (0 or 255).
    pub fn load_mask_visib(&self, im_id: u32, gt_id: usize) -> Result<GrayImage> {
        images::read_mask(
            &layout::mask_visib_path(&self.dir, im_id, gt_id),
            self.image_size,
        )
    }
}
