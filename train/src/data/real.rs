//! Frame sources over real datasets in their own layouts: YCB-Video's native folders
//! ([`YcbvSource`]) and DenseFusion's `Linemod_preprocessed` ([`LinemodSource`]), read through
//! `scenes::real`.
//!
//! Object ids are the datasets' own, which are also the BOP ids: YCB-Video class ids 1..21
//! (BOP `ycbv`) and LineMod object numbers 1..15 (BOP `lm`), so an [`super::ObjectTable`] made
//! from a catalogue of those BOP models (or of the YCB meshes) matches the frames.
//!
//! YCB-Video's files give poses in the frame of `models/<class>/points.xyz`, which is not the
//! frame of the YCB meshes the catalogue holds; a [`YcbvSource`] made with
//! [`YcbvSource::open`] expresses every pose in the catalogue mesh's frame instead
//! ([`PoseFrame::Mesh`]), so that training on rendered YCB meshes and on real frames agree.
//! The offsets take about 2 s per object in a debug build: they are computed once per source,
//! and [`YcbvSource::mesh_offsets`] plus [`YcbvSource::with_pose_frame`] let a caller compute
//! them once for several sources (a training and a validation split).

use std::collections::BTreeMap;
use std::path::Path;

use scenes::real::mesh_offset::offsets_only;
use scenes::real::{
    LinemodObject, LinemodPreprocessed, MaskSource, PoseFrame, YcbMeta, YcbVideo, ycbv_mesh_offsets,
};
use scenes::{AnnotatedFrame, Catalogue, Pose};

use super::source::{FrameSource, InstanceInfo};
use crate::error::{Result, TrainError};

/// Which YCB-Video frames a [`YcbvSource`] lists.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum YcbvFrames {
    /// The frame ids of `image_sets/<name>.txt` (`train`, `val`, `keyframe`, `trainval`), in
    /// file order.
    ImageSet(String),
    /// Every frame of every `data/NNNN/` folder, then of `data_syn/`, each folder sorted (a
    /// folder that is absent contributes nothing).
    All,
    /// These frame ids (`"data/0048/000001"`, `"data_syn/000000"`), in this order.
    Ids(Vec<String>),
}

impl YcbvFrames {
    /// `all` for [`YcbvFrames::All`], anything else the name of an image set.
    pub fn parse(s: &str) -> YcbvFrames {
        match s {
            "all" => YcbvFrames::All,
            name => YcbvFrames::ImageSet(name.to_string()),
        }
    }
}

/// The frames of a YCB-Video root in its native layout; see the module documentation.
#[derive(Debug, Clone)]
pub struct YcbvSource {
    name: String,
    dataset: YcbVideo,
    ids: Vec<String>,
}

impl YcbvSource {
    /// The frames `frames` of the dataset at `root`, with poses in the frame of `catalogue`'s
    /// meshes: the offsets of every catalogue object that the dataset's `models/` also holds
    /// are computed here (see [`YcbvSource::mesh_offsets`]). A frame that shows a class
    /// without an offset is an error when it is read.
    pub fn open(root: &Path, frames: &YcbvFrames, catalogue: &Catalogue) -> Result<YcbvSource> {
        let dataset = YcbVideo::open(root)?;
        let offsets = YcbvSource::mesh_offsets(&dataset, catalogue)?;
        YcbvSource::new(dataset.with_pose_frame(PoseFrame::Mesh(offsets)), frames)
    }

    /// The frames `frames` of the dataset at `root`, with poses in `pose_frame`: the files'
    /// own (`points.xyz`) frame, or the mesh frame with offsets computed earlier.
    pub fn with_pose_frame(
        root: &Path,
        frames: &YcbvFrames,
        pose_frame: PoseFrame,
    ) -> Result<YcbvSource> {
        YcbvSource::new(YcbVideo::open(root)?.with_pose_frame(pose_frame), frames)
    }

    /// The frames `frames` of an opened dataset, read with its pose frame.
    pub fn new(dataset: YcbVideo, frames: &YcbvFrames) -> Result<YcbvSource> {
        let (ids, what) = match frames {
            YcbvFrames::ImageSet(set) => (dataset.list(set)?, format!("image set {set}")),
            YcbvFrames::All => (all_ids(&dataset)?, "all frames".to_string()),
            YcbvFrames::Ids(ids) => (ids.clone(), format!("{} listed frames", ids.len())),
        };
        Ok(YcbvSource {
            name: format!("{} ({what})", dataset.root().display()),
            dataset,
            ids,
        })
    }

    /// The offsets (mesh frame to `points.xyz` frame, mm) of every object of `catalogue`
    /// whose name is one of the dataset's classes and whose `points.xyz` exists, by class id:
    /// what [`PoseFrame::Mesh`] takes. About 2 s per object in a debug build.
    pub fn mesh_offsets(dataset: &YcbVideo, catalogue: &Catalogue) -> Result<BTreeMap<u32, Pose>> {
        let offsets = ycbv_mesh_offsets(dataset, catalogue)?;
        for (id, o) in &offsets {
            tracing::debug!(
                class = id,
                rms_mm = o.rms_mm,
                "YCB-Video points.xyz aligned onto the catalogue mesh"
            );
        }
        Ok(offsets_only(&offsets))
    }

    /// The dataset (its root, classes and pose frame).
    pub fn dataset(&self) -> &YcbVideo {
        &self.dataset
    }

    /// The frame ids, in source order.
    pub fn ids(&self) -> &[String] {
        &self.ids
    }

    fn id(&self, i: usize) -> Result<&str> {
        self.ids.get(i).map(String::as_str).ok_or_else(|| {
            TrainError::Invalid(format!(
                "{}: frame {i} asked for, but the source has {} frames",
                self.name,
                self.ids.len()
            ))
        })
    }
}

/// The ids of `data/*/` (folders in name order) and then `data_syn/`.
fn all_ids(dataset: &YcbVideo) -> Result<Vec<String>> {
    let mut ids = Vec::new();
    let data = dataset.root().join("data");
    if data.is_dir() {
        let mut videos = Vec::new();
        let entries = std::fs::read_dir(&data).map_err(|e| scenes::Error::io(&data, e))?;
        for entry in entries {
            let entry = entry.map_err(|e| scenes::Error::io(&data, e))?;
            if entry.path().is_dir()
                && let Some(name) = entry.file_name().to_str()
            {
                videos.push(name.to_string());
            }
        }
        videos.sort();
        for video in videos {
            ids.extend(dataset.ids_in(&format!("data/{video}"))?);
        }
    }
    if dataset.root().join("data_syn").is_dir() {
        ids.extend(dataset.ids_in("data_syn")?);
    }
    Ok(ids)
}

impl FrameSource for YcbvSource {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.ids.len()
    }

    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        Ok(self.dataset.frame(self.id(i)?)?)
    }

    /// From `meta.mat` alone (`cls_indexes`, in the order of the frame's objects); the
    /// number of pixels with depth is left to the sample.
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        let id = self.id(i)?;
        let meta: YcbMeta = self.dataset.meta(id)?;
        Ok(meta
            .cls_indexes
            .iter()
            .map(|&obj_id| InstanceInfo {
                obj_id,
                max_valid_depth_px: None,
            })
            .collect())
    }
}

/// Which frames of each object folder a [`LinemodSource`] lists.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LinemodFrames {
    /// The frame numbers of `data/NN/<name>.txt` (`train`, `test`), in file order.
    List(String),
    /// Every frame `gt.yml` annotates, in frame order.
    All,
}

impl LinemodFrames {
    /// `all` for [`LinemodFrames::All`], anything else a list name.
    pub fn parse(s: &str) -> LinemodFrames {
        match s {
            "all" => LinemodFrames::All,
            name => LinemodFrames::List(name.to_string()),
        }
    }
}

/// The frames of one or more object folders of a `Linemod_preprocessed` root, folder after
/// folder; each frame holds the folder's one object (see `scenes::real::linemod`).
#[derive(Debug, Clone)]
pub struct LinemodSource {
    name: String,
    objects: Vec<LinemodObject>,
    /// (index into `objects`, frame number) of each frame.
    frames: Vec<(usize, u32)>,
    mask: MaskSource,
}

impl LinemodSource {
    /// The frames `frames` of the folders `data/NN` of `obj_ids` (all folders when empty),
    /// with masks from `mask`: the ground truth for training, SegNet's for DenseFusion's
    /// evaluation (then no ground-truth box reaches the sample either).
    pub fn open(
        root: &Path,
        obj_ids: &[u32],
        frames: &LinemodFrames,
        mask: MaskSource,
    ) -> Result<LinemodSource> {
        let dataset = LinemodPreprocessed::open(root)?;
        let ids = if obj_ids.is_empty() {
            dataset.objects()?
        } else {
            obj_ids.to_vec()
        };
        if ids.is_empty() {
            return Err(TrainError::Invalid(format!(
                "{}: no object folders data/NN; expected a Linemod_preprocessed root",
                root.display()
            )));
        }
        let mut objects = Vec::with_capacity(ids.len());
        let mut list = Vec::new();
        for id in ids {
            let object = dataset.object(id)?;
            let numbers = match frames {
                LinemodFrames::List(name) => object.list(name)?,
                LinemodFrames::All => object.gt().keys().copied().collect(),
            };
            list.extend(numbers.into_iter().map(|n| (objects.len(), n)));
            objects.push(object);
        }
        let what = match frames {
            LinemodFrames::List(name) => format!("{name}.txt"),
            LinemodFrames::All => "all frames".to_string(),
        };
        let masks = match mask {
            MaskSource::GroundTruth => "",
            MaskSource::SegNet => ", SegNet masks",
        };
        Ok(LinemodSource {
            name: format!(
                "{} (objects {:?}, {what}{masks})",
                root.display(),
                objects
                    .iter()
                    .map(LinemodObject::obj_id)
                    .collect::<Vec<_>>()
            ),
            objects,
            frames: list,
            mask,
        })
    }

    /// The object id and frame number of frame `i`.
    pub fn frame_id(&self, i: usize) -> Option<(u32, u32)> {
        let &(o, n) = self.frames.get(i)?;
        Some((self.objects[o].obj_id(), n))
    }

    /// The object folders, in source order.
    pub fn objects(&self) -> &[LinemodObject] {
        &self.objects
    }

    pub fn mask_source(&self) -> MaskSource {
        self.mask
    }

    fn located(&self, i: usize) -> Result<(&LinemodObject, u32)> {
        let &(o, n) = self.frames.get(i).ok_or_else(|| {
            TrainError::Invalid(format!(
                "{}: frame {i} asked for, but the source has {} frames",
                self.name,
                self.frames.len()
            ))
        })?;
        Ok((&self.objects[o], n))
    }
}

impl FrameSource for LinemodSource {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.frames.len()
    }

    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        let (object, n) = self.located(i)?;
        Ok(object.frame(n, self.mask)?)
    }

    /// The folder's object, without reading the images.
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        let (object, _) = self.located(i)?;
        Ok(vec![InstanceInfo {
            obj_id: object.obj_id(),
            max_valid_depth_px: None,
        }])
    }
}
