//! Where annotated frames come from: the [`FrameSource`] trait, implemented here for a BOP
//! split and for frames held in memory.
//!
//! A source lists its frames by index and reads one on demand; the loader reads a frame once
//! per instance it samples and keeps none. Readers of other layouts (YCB-Video's and
//! LineMod's native folders) implement the trait with `len`, `frame` and `name`; overriding
//! [`FrameSource::instances`] lets the item index be built without decoding images.

use std::path::Path;

use scenes::AnnotatedFrame;
use scenes::bop::{BopScene, BopSplit};

use crate::error::Result;

/// What the item index needs to know about one instance of a frame, before any image is
/// read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InstanceInfo {
    pub obj_id: u32,
    /// At most this many of the instance's visible pixels have a depth reading; `None` when
    /// the source cannot tell without reading the frame (then the sample itself checks).
    pub max_valid_depth_px: Option<u64>,
}

/// A dataset of annotated frames, by index `0..len()`. Object-safe, and shared between the
/// loader's worker threads.
pub trait FrameSource: Send + Sync {
    /// A short name for messages and logs (a folder, a dataset name).
    fn name(&self) -> &str;

    /// Number of frames.
    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `i` (`i < len()`), read from its files; errors name the file.
    fn frame(&self, i: usize) -> Result<AnnotatedFrame>;

    /// The instances of frame `i`, in the order of [`AnnotatedFrame::objects`]. The default
    /// reads the frame and counts each instance's visible pixels with depth exactly; sources
    /// that know their annotations without decoding images should override it.
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        let frame = self.frame(i)?;
        let depth = frame.depth_mm.as_raw();
        Ok(frame
            .objects
            .iter()
            .map(|o| {
                let valid = o
                    .mask_visib
                    .as_raw()
                    .iter()
                    .zip(depth)
                    .filter(|&(&m, &d)| m != 0 && d.is_finite() && d > 0.0)
                    .count();
                InstanceInfo {
                    obj_id: o.obj_id,
                    max_valid_depth_px: Some(valid as u64),
                }
            })
            .collect())
    }
}

/// Every image of every scene of a BOP split, in scene then image order.
#[derive(Debug, Clone)]
pub struct BopSource {
    name: String,
    scenes: Vec<BopScene>,
    /// (index into `scenes`, im_id) of each frame.
    frames: Vec<(usize, u32)>,
}

impl BopSource {
    /// Opens the split folder (with `../camera.json` when present) and reads every scene's
    /// annotations; images are read later, one frame at a time.
    pub fn open(split_dir: &Path) -> Result<BopSource> {
        BopSource::from_split(&BopSplit::open(split_dir)?)
    }

    /// All scenes of an opened split.
    pub fn from_split(split: &BopSplit) -> Result<BopSource> {
        let mut scenes = Vec::new();
        let mut frames = Vec::new();
        for scene_id in split.scene_ids()? {
            let scene = split.scene(scene_id)?;
            frames.extend(scene.image_ids().into_iter().map(|im| (scenes.len(), im)));
            scenes.push(scene);
        }
        Ok(BopSource {
            name: split.dir().display().to_string(),
            scenes,
            frames,
        })
    }

    /// The scene and image id of frame `i`.
    pub fn image(&self, i: usize) -> Option<(&BopScene, u32)> {
        let &(s, im) = self.frames.get(i)?;
        Some((&self.scenes[s], im))
    }

    fn located(&self, i: usize) -> Result<(&BopScene, u32)> {
        self.image(i).ok_or_else(|| {
            crate::TrainError::Invalid(format!(
                "{}: frame {i} asked for, but the split has {} frames",
                self.name,
                self.frames.len()
            ))
        })
    }
}

impl FrameSource for BopSource {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.frames.len()
    }

    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        let (scene, im_id) = self.located(i)?;
        Ok(scene.annotated_frame(im_id)?)
    }

    /// From `scene_gt.json`, with `scene_gt_info.json`'s counts when the scene has them:
    /// both `px_count_valid` (silhouette pixels with depth) and `px_count_visib` (visible
    /// pixels) bound the number of visible pixels with depth from above.
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        let (scene, im_id) = self.located(i)?;
        let infos = scene.gt_info(im_id);
        Ok(scene
            .gt(im_id)
            .iter()
            .enumerate()
            .map(|(gt_id, gt)| InstanceInfo {
                obj_id: gt.obj_id,
                max_valid_depth_px: infos
                    .and_then(|i| i.get(gt_id))
                    .map(|i| i.px_count_valid.min(i.px_count_visib)),
            })
            .collect())
    }
}

/// Frames held in memory (frames rendered on the fly, tests).
#[derive(Debug, Clone)]
pub struct FrameList {
    pub name: String,
    pub frames: Vec<AnnotatedFrame>,
}

impl FrameSource for FrameList {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.frames.len()
    }

    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        self.frames.get(i).cloned().ok_or_else(|| {
            crate::TrainError::Invalid(format!(
                "{}: frame {i} asked for, but the list has {} frames",
                self.name,
                self.frames.len()
            ))
        })
    }
}
