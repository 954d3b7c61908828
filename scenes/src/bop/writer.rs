//! Writing a BOP split frame by frame, so that a killed renderer can resume.
//!
//! The design, for a renderer that writes the frames of a scene in order and may be killed:
//! - Each image file is written atomically (temp file + rename), so a file under its final
//!   name is always whole.
//! - A frame's images are written **before** its annotations. The three scene JSON files are
//!   the commit record: they are rewritten whole, atomically, from per-scene annotations kept
//!   in memory (one pre-serialised line per image, so a rewrite is a concatenation).
//! - A frame is **complete** when all three JSON files on disk have its entry and all its
//!   image files exist ([`SplitWriter::completed_frames`]). A kill at any point leaves each
//!   frame either complete or not; an incomplete frame is simply rendered again.
//! - The JSON files are rewritten after every `flush_every` recorded frames (default 1: every
//!   frame is durable when `write_frame` returns) and at [`SplitWriter::finish_scene`].
//! - When a scene is touched the first time by a writer, its existing JSON files are loaded
//!   and only complete frames are kept; leftover `.*.tmp` files of killed writes are removed.
//! - Replacing a recorded frame first drops its entry from the JSON files, so a kill while its
//!   images are being replaced cannot leave a mix of old and new images marked complete.
//!
//! One writer per scene at a time; different scenes may be written by different processes.
//! Every frame's `depth_scale` must be the one in `camera.json` (depth is quantised with it).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};

use super::camera::{CameraEntry, DatasetCamera, read_scene_camera};
use super::gt::{GtEntry, gt_line, read_scene_gt};
use super::gt_info::{GtInfo, gt_info_line, read_scene_gt_info};
use super::images::{self, DepthMm, RgbFormat};
use super::json;
use super::layout;
use crate::error::{Error, Result};

/// What a [`SplitWriter`] writes per frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriterOptions {
    /// RGB file format (default JPEG quality 95, as BOP PBR splits).
    pub rgb: RgbFormat,
    /// Whether frames have a depth image (`depth/`); default true.
    pub depth: bool,
    /// Whether frames also get exact float depth as EXR (`depth_exr/`); default false.
    pub depth_exr: bool,
    /// Whether frames also get linear RGB as EXR (`rgb_linear/`); default false.
    pub rgb_linear_exr: bool,
    /// Whether frames have `mask/` and `mask_visib/` images; default true.
    pub masks: bool,
    /// Rewrite the scene JSON files after this many recorded frames (at least 1; default 1).
    /// Larger values save I/O on long scenes at the price of re-rendering up to this many
    /// frames after a kill.
    pub flush_every: usize,
}

impl Default for WriterOptions {
    fn default() -> Self {
        WriterOptions {
            rgb: RgbFormat::default(),
            depth: true,
            depth_exr: false,
            rgb_linear_exr: false,
            masks: true,
            flush_every: 1,
        }
    }
}

/// The image files of one frame. Masks are indexed by `gt_id` (the order of the frame's
/// [`GtEntry`] list); any nonzero mask pixel is stored as 255.
#[derive(Debug, Clone, Copy)]
pub struct FrameImages<'a> {
    pub rgb: &'a RgbImage,
    /// Linear RGB radiance, required when [`WriterOptions::rgb_linear_exr`] is set.
    pub rgb_linear: Option<&'a image::Rgb32FImage>,
    /// Depth in millimetres (0 = missing), quantised with the frame's `depth_scale`.
    pub depth_mm: Option<&'a DepthMm>,
    pub masks: &'a [GrayImage],
    pub masks_visib: &'a [GrayImage],
}

/// The annotations of one frame: its `scene_camera`, `scene_gt` and `scene_gt_info` entries.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameAnnotations {
    pub camera: CameraEntry,
    pub gt: Vec<GtEntry>,
    /// Aligned with `gt`.
    pub gt_info: Vec<GtInfo>,
}

/// One scene's annotations, as the lines of its three JSON files.
#[derive(Debug, Default)]
struct SceneState {
    camera: BTreeMap<u32, String>,
    gt: BTreeMap<u32, String>,
    gt_info: BTreeMap<u32, String>,
    /// Frames recorded (or dropped) since the last rewrite.
    pending: usize,
    dirty: bool,
}

/// Writes one split folder of a dataset (e.g. `out/train_pbr`), with `camera.json` at the
/// dataset root. See the module documentation for the crash-safety design.
#[derive(Debug)]
pub struct SplitWriter {
    split_dir: PathBuf,
    camera: DatasetCamera,
    options: WriterOptions,
    scenes: BTreeMap<u32, SceneState>,
}

impl SplitWriter {
    /// Prepares `dataset_root/split`, writing `dataset_root/camera.json`. An existing
    /// `camera.json` must hold the same values (a dataset has one camera).
    pub fn create(
        dataset_root: &Path,
        split: &str,
        camera: DatasetCamera,
        options: WriterOptions,
    ) -> Result<Self> {
        if options.flush_every == 0 {
            return Err(Error::Invalid(
                "WriterOptions::flush_every must be at least 1".into(),
            ));
        }
        if let RgbFormat::Jpeg { quality } = options.rgb
            && !(1..=100).contains(&quality)
        {
            return Err(Error::Invalid(format!(
                "WriterOptions::rgb: JPEG quality must be 1..=100, found {quality}"
            )));
        }
        if split.is_empty() || split.contains(['/', '\\']) || split == "." || split == ".." {
            return Err(Error::Invalid(format!(
                "split name {split:?}: expected a single folder name such as \"train_pbr\""
            )));
        }
        let cam_path = dataset_root.join(layout::CAMERA_JSON);
        if cam_path.exists() {
            let existing = DatasetCamera::read(&cam_path)?;
            if existing != camera {
                return Err(Error::Invalid(format!(
                    "{}: already holds a different camera ({existing:?}, not {camera:?})",
                    cam_path.display()
                )));
            }
        } else {
            crate::io::write_atomic(&cam_path, camera.to_json()?.as_bytes())?;
        }
        let split_dir = dataset_root.join(split);
        std::fs::create_dir_all(&split_dir).map_err(|e| Error::io(&split_dir, e))?;
        Ok(SplitWriter {
            split_dir,
            camera,
            options,
            scenes: BTreeMap::new(),
        })
    }

    pub fn split_dir(&self) -> &Path {
        &self.split_dir
    }

    pub fn camera(&self) -> &DatasetCamera {
        &self.camera
    }

    pub fn options(&self) -> &WriterOptions {
        &self.options
    }

    /// The frames of `scene_id` that are complete **on disk**: present in all three JSON
    /// files, with every image file this writer's options call for. Frames recorded but not
    /// yet flushed are not included.
    pub fn completed_frames(&self, scene_id: u32) -> Result<BTreeSet<u32>> {
        Ok(self.load_complete(scene_id)?.0)
    }

    /// Loads scene `scene_id` for writing (done implicitly by `write_frame` and
    /// `record_frame`): keeps its complete frames, drops the rest at the next rewrite, removes
    /// leftover temporaries. Returns the complete frames, which a resuming renderer skips.
    pub fn begin_scene(&mut self, scene_id: u32) -> Result<BTreeSet<u32>> {
        Ok(self.state(scene_id)?.camera.keys().copied().collect())
    }

    /// Writes one frame: its images, then its annotations (and the JSON files, per
    /// `flush_every`). Replaces the frame if it was already written.
    pub fn write_frame(
        &mut self,
        scene_id: u32,
        im_id: u32,
        images: &FrameImages,
        annotations: FrameAnnotations,
    ) -> Result<()> {
        self.check_annotations(scene_id, im_id, &annotations)?;
        if self.options.masks && images.masks.len() != annotations.gt.len() {
            return Err(Error::Invalid(format!(
                "scene {scene_id}, image {im_id}: {} masks for {} annotated instances",
                images.masks.len(),
                annotations.gt.len()
            )));
        }
        // Un-commit a previous version first (see the module documentation).
        let state = self.state(scene_id)?;
        let was_recorded = state.camera.remove(&im_id).is_some()
            | state.gt.remove(&im_id).is_some()
            | state.gt_info.remove(&im_id).is_some();
        if was_recorded {
            self.flush_scene(scene_id)?;
        }
        self.write_frame_images(scene_id, im_id, images)?;
        self.record_frame(scene_id, im_id, annotations)
    }

    /// Writes only a frame's image files (with `&self`, so frames can be written in parallel);
    /// [`record_frame`](Self::record_frame) then commits it. The scene must have been begun
    /// ([`begin_scene`](Self::begin_scene)); a frame already recorded is refused (replace
    /// those with [`write_frame`](Self::write_frame)).
    pub fn write_frame_images(
        &self,
        scene_id: u32,
        im_id: u32,
        images: &FrameImages,
    ) -> Result<()> {
        // Without the scene's state we could not tell a committed frame from a new one.
        let Some(state) = self.scenes.get(&scene_id) else {
            return Err(Error::Invalid(format!(
                "scene {scene_id}: call begin_scene before write_frame_images"
            )));
        };
        if state.camera.contains_key(&im_id) {
            return Err(Error::Invalid(format!(
                "scene {scene_id}, image {im_id}: already recorded; use write_frame to replace it"
            )));
        }
        self.check_images(scene_id, im_id, images)?;
        let dir = layout::scene_dir(&self.split_dir, scene_id);
        if self.options.masks {
            for (gt_id, (m, v)) in images.masks.iter().zip(images.masks_visib).enumerate() {
                images::write_mask(&layout::mask_path(&dir, im_id, gt_id), m)?;
                images::write_mask(&layout::mask_visib_path(&dir, im_id, gt_id), v)?;
            }
            // Masks of a previous, longer version of this frame would be mistaken for ours.
            for gt_id in images.masks.len().. {
                let (m, v) = (
                    layout::mask_path(&dir, im_id, gt_id),
                    layout::mask_visib_path(&dir, im_id, gt_id),
                );
                if !m.exists() && !v.exists() {
                    break;
                }
                for p in [m, v] {
                    if p.exists() {
                        std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                    }
                }
            }
        }
        if let Some(depth) = images.depth_mm {
            // record_frame insists that every frame uses camera.json's depth_scale.
            let scale = self.camera.depth_scale;
            images::write_depth(&layout::depth_path(&dir, im_id), depth, scale)?;
            if self.options.depth_exr {
                super::write_depth_exr(&layout::depth_exr_path(&dir, im_id), depth)?;
            }
        }
        if let Some(linear) = images.rgb_linear.filter(|_| self.options.rgb_linear_exr) {
            super::write_rgb_linear_exr(&layout::rgb_linear_exr_path(&dir, im_id), linear)?;
        }
        images::write_rgb(
            &layout::rgb_path(&dir, im_id, self.options.rgb.extension()),
            images.rgb,
            self.options.rgb,
        )
    }

    /// Records a frame whose images are on disk; the JSON files are rewritten per
    /// `flush_every`. Fails if an image file the options call for is missing.
    pub fn record_frame(
        &mut self,
        scene_id: u32,
        im_id: u32,
        annotations: FrameAnnotations,
    ) -> Result<()> {
        self.check_annotations(scene_id, im_id, &annotations)?;
        let dir = layout::scene_dir(&self.split_dir, scene_id);
        if let Some(missing) = self
            .frame_files(&dir, im_id, annotations.gt.len())
            .into_iter()
            .find(|p| !p.is_file())
        {
            return Err(Error::io(
                &missing,
                std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "frame image missing; write the frame's images before recording it",
                ),
            ));
        }
        let cam_line = annotations
            .camera
            .json_line(&dir.join(layout::SCENE_CAMERA_JSON), im_id)?;
        let gt_line = gt_line(&dir.join(layout::SCENE_GT_JSON), im_id, &annotations.gt)?;
        let info_line = gt_info_line(
            &dir.join(layout::SCENE_GT_INFO_JSON),
            im_id,
            &annotations.gt_info,
        )?;
        let flush_every = self.options.flush_every;
        let state = self.state(scene_id)?;
        state.camera.insert(im_id, cam_line);
        state.gt.insert(im_id, gt_line);
        state.gt_info.insert(im_id, info_line);
        state.pending += 1;
        state.dirty = true;
        if state.pending >= flush_every {
            self.flush_scene(scene_id)?;
        }
        Ok(())
    }

    /// Rewrites the scene's three JSON files now (if anything changed).
    pub fn flush_scene(&mut self, scene_id: u32) -> Result<()> {
        let dir = layout::scene_dir(&self.split_dir, scene_id);
        let Some(state) = self.scenes.get_mut(&scene_id) else {
            return Ok(());
        };
        if !state.dirty {
            return Ok(());
        }
        // Any order is safe: a frame counts as complete only when all three files have it.
        for (name, lines) in [
            (layout::SCENE_GT_INFO_JSON, &state.gt_info),
            (layout::SCENE_GT_JSON, &state.gt),
            (layout::SCENE_CAMERA_JSON, &state.camera),
        ] {
            crate::io::write_atomic(&dir.join(name), json::layout(lines.values()).as_bytes())?;
        }
        state.pending = 0;
        state.dirty = false;
        Ok(())
    }

    /// Flushes the scene and drops its annotations from memory.
    pub fn finish_scene(&mut self, scene_id: u32) -> Result<()> {
        self.flush_scene(scene_id)?;
        self.scenes.remove(&scene_id);
        Ok(())
    }

    /// Flushes every scene.
    pub fn finish(mut self) -> Result<()> {
        let ids: Vec<u32> = self.scenes.keys().copied().collect();
        for id in ids {
            self.finish_scene(id)?;
        }
        Ok(())
    }

    /// The image files a complete frame with `n_gt` instances has.
    fn frame_files(&self, dir: &Path, im_id: u32, n_gt: usize) -> Vec<PathBuf> {
        let mut files = vec![layout::rgb_path(dir, im_id, self.options.rgb.extension())];
        if self.options.rgb_linear_exr {
            files.push(layout::rgb_linear_exr_path(dir, im_id));
        }
        if self.options.depth {
            files.push(layout::depth_path(dir, im_id));
            if self.options.depth_exr {
                files.push(layout::depth_exr_path(dir, im_id));
            }
        }
        if self.options.masks {
            for gt_id in 0..n_gt {
                files.push(layout::mask_path(dir, im_id, gt_id));
                files.push(layout::mask_visib_path(dir, im_id, gt_id));
            }
        }
        files
    }

    /// Reads the scene's JSON files from disk and returns the complete frames with their
    /// entries (empty when the files are absent).
    #[allow(clippy::type_complexity)]
    fn load_complete(
        &self,
        scene_id: u32,
    ) -> Result<(
        BTreeSet<u32>,
        BTreeMap<u32, CameraEntry>,
        BTreeMap<u32, Vec<GtEntry>>,
        BTreeMap<u32, Vec<GtInfo>>,
    )> {
        let dir = layout::scene_dir(&self.split_dir, scene_id);
        let paths = [
            dir.join(layout::SCENE_CAMERA_JSON),
            dir.join(layout::SCENE_GT_JSON),
            dir.join(layout::SCENE_GT_INFO_JSON),
        ];
        if paths.iter().any(|p| !p.is_file()) {
            return Ok(Default::default());
        }
        let camera = read_scene_camera(&paths[0])?;
        let gt = read_scene_gt(&paths[1])?;
        let info = read_scene_gt_info(&paths[2])?;
        let complete = camera
            .keys()
            .copied()
            .filter(|id| {
                let (Some(g), Some(i)) = (gt.get(id), info.get(id)) else {
                    return false;
                };
                g.len() == i.len()
                    && self
                        .frame_files(&dir, *id, g.len())
                        .iter()
                        .all(|p| p.is_file())
            })
            .collect();
        Ok((complete, camera, gt, info))
    }

    /// The scene's in-memory state, loaded from disk (complete frames only) on first use.
    fn state(&mut self, scene_id: u32) -> Result<&mut SceneState> {
        if !self.scenes.contains_key(&scene_id) {
            let dir = layout::scene_dir(&self.split_dir, scene_id);
            let (complete, camera, gt, info) = self.load_complete(scene_id)?;
            let mut s = SceneState::default();
            for &id in &complete {
                s.camera.insert(
                    id,
                    camera[&id].json_line(&dir.join(layout::SCENE_CAMERA_JSON), id)?,
                );
                s.gt.insert(id, gt_line(&dir.join(layout::SCENE_GT_JSON), id, &gt[&id])?);
                s.gt_info.insert(
                    id,
                    gt_info_line(&dir.join(layout::SCENE_GT_INFO_JSON), id, &info[&id])?,
                );
            }
            // Entries of incomplete frames are dropped at the next rewrite.
            s.dirty = camera.len() != complete.len()
                || gt.len() != complete.len()
                || info.len() != complete.len();
            remove_temporaries(&dir)?;
            self.scenes.insert(scene_id, s);
        }
        Ok(self.scenes.get_mut(&scene_id).expect("inserted above"))
    }

    fn check_annotations(&self, scene_id: u32, im_id: u32, a: &FrameAnnotations) -> Result<()> {
        if a.gt_info.len() != a.gt.len() {
            return Err(Error::Invalid(format!(
                "scene {scene_id}, image {im_id}: {} gt_info entries for {} gt entries",
                a.gt_info.len(),
                a.gt.len()
            )));
        }
        if a.camera.depth_scale != self.camera.depth_scale {
            return Err(Error::Invalid(format!(
                "scene {scene_id}, image {im_id}: depth_scale {} differs from camera.json's {}",
                a.camera.depth_scale, self.camera.depth_scale
            )));
        }
        a.camera.check(&format!("scene {scene_id}, image {im_id}"))
    }

    fn check_images(&self, scene_id: u32, im_id: u32, f: &FrameImages) -> Result<()> {
        let want = (self.camera.width, self.camera.height);
        let place = format!("scene {scene_id}, image {im_id}");
        let size_err = |what: &str, got: (u32, u32)| {
            Error::Invalid(format!(
                "{place}: {what} is {}x{}, expected {}x{} (camera.json)",
                got.0, got.1, want.0, want.1
            ))
        };
        if f.rgb.dimensions() != want {
            return Err(size_err("rgb", f.rgb.dimensions()));
        }
        match (self.options.rgb_linear_exr, f.rgb_linear) {
            (true, None) => {
                return Err(Error::Invalid(format!(
                    "{place}: linear RGB missing (WriterOptions::rgb_linear_exr is set)"
                )));
            }
            (true, Some(l)) if l.dimensions() != want => {
                return Err(size_err("linear rgb", l.dimensions()));
            }
            _ => {}
        }
        match (self.options.depth, f.depth_mm) {
            (true, None) => return Err(Error::Invalid(format!("{place}: depth image missing"))),
            (false, Some(_)) => {
                return Err(Error::Invalid(format!(
                    "{place}: depth given but WriterOptions::depth is false"
                )));
            }
            (true, Some(d)) if d.dimensions() != want => {
                return Err(size_err("depth", d.dimensions()));
            }
            _ => {}
        }
        if self.options.masks {
            if f.masks.len() != f.masks_visib.len() {
                return Err(Error::Invalid(format!(
                    "{place}: {} masks but {} visible masks",
                    f.masks.len(),
                    f.masks_visib.len()
                )));
            }
            for (i, m) in f.masks.iter().chain(f.masks_visib).enumerate() {
                if m.dimensions() != want {
                    return Err(size_err(&format!("mask {i}"), m.dimensions()));
                }
            }
        }
        Ok(())
    }
}

/// Removes leftovers of killed atomic writes (`.NAME.PID-N.tmp`) in a scene folder.
fn remove_temporaries(scene_dir: &Path) -> Result<()> {
    let mut dirs = vec![scene_dir.to_path_buf()];
    for sub in ["rgb", "depth", "depth_exr", "mask", "mask_visib"] {
        dirs.push(scene_dir.join(sub));
    }
    for dir in dirs {
        let Ok(rd) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in rd.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if name.starts_with('.') && name.ends_with(".tmp") {
                let p = entry.path();
                std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            }
        }
    }
    Ok(())
}
