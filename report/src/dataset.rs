//! The report of a rendered (or any BOP) split: what is in it, as BlenderProc's `vis` and
//! bop_toolkit's `vis_gt_poses` show it, plus the distributions a dataset is checked by.
//!
//! Figures (`dataset.svg`): the visible fraction of each instance (`visib_fract` of
//! `scene_gt_info.json`), instances per frame, the camera's distance to each instance and its
//! elevation above the instance's support plane, and the instances per object. The distance
//! is `|cam_t_m2c|`. The elevation is the angle between the line from the object to the
//! camera and the horizontal plane: the world's, `z` up, where `scene_camera.json` gives
//! `cam_R_w2c`/`cam_t_w2c` (pam's renders put the support plane at `z = 0`), otherwise the
//! plane normal to the object's own `z` axis (upright objects stand on it).
//!
//! The grid shows up to `max_frames` frames spread evenly over the split: the RGB image with
//! each ground-truth pose's axes, the depth in false colour and the visible masks.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use scenes::bop::{BopScene, BopSplit, CameraEntry, GtEntry};
use scenes::glam::DVec3;
use scenes::{Error, Result};

use crate::html::{Card, Page, Picture, write_report};
use crate::plot::{Bars, Histogram, Plot, figure_svg};
use crate::thumbs;

/// What the dataset report shows.
#[derive(Debug, Clone)]
pub struct DatasetReportOptions {
    /// Frames in the grid, spread evenly over the split.
    pub max_frames: usize,
    /// Width of each thumbnail, pixels.
    pub thumb_width: u32,
    /// Object names by id, for legends (ids are shown where a name is missing).
    pub names: BTreeMap<u32, String>,
    /// Object diameters by id, mm: the drawn axes are half a diameter long (50 mm without).
    pub diameters_mm: BTreeMap<u32, f64>,
}

impl Default for DatasetReportOptions {
    fn default() -> Self {
        DatasetReportOptions {
            max_frames: 48,
            thumb_width: 320,
            names: BTreeMap::new(),
            diameters_mm: BTreeMap::new(),
        }
    }
}

/// The numbers behind the dataset report's figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DatasetStats {
    pub frames: usize,
    pub instances: usize,
    /// Per instance, where `scene_gt_info.json` exists.
    pub visib_fract: Vec<f64>,
    pub instances_per_frame: Vec<usize>,
    /// Per instance, mm.
    pub distance_mm: Vec<f64>,
    /// Per instance, degrees.
    pub elevation_deg: Vec<f64>,
    /// Instances per object id.
    pub per_object: BTreeMap<u32, usize>,
}

impl DatasetStats {
    /// The statistics of every frame of `split`.
    pub fn of_split(split: &BopSplit) -> Result<DatasetStats> {
        Ok(Self::of_scenes(&open_scenes(split)?))
    }

    /// The statistics of every frame of `scenes`.
    fn of_scenes(scenes: &[BopScene]) -> DatasetStats {
        let mut stats = DatasetStats::default();
        for scene in scenes {
            for im_id in scene.image_ids() {
                let gts = scene.gt(im_id);
                stats.frames += 1;
                stats.instances += gts.len();
                stats.instances_per_frame.push(gts.len());
                if let Some(infos) = scene.gt_info(im_id) {
                    stats
                        .visib_fract
                        .extend(infos.iter().map(|i| i.visib_fract));
                }
                for gt in gts {
                    *stats.per_object.entry(gt.obj_id).or_default() += 1;
                    stats.distance_mm.push(gt.pose.t_mm.length());
                    if let Some(e) = elevation_deg(gt, scene.camera(im_id)) {
                        stats.elevation_deg.push(e);
                    }
                }
            }
        }
        stats
    }
}

/// Every scene of `split`, each read once.
fn open_scenes(split: &BopSplit) -> Result<Vec<BopScene>> {
    split
        .scene_ids()?
        .into_iter()
        .map(|id| split.scene(id))
        .collect()
}

/// The camera's elevation seen from the instance, degrees (see the module documentation).
pub fn elevation_deg(gt: &GtEntry, camera: Option<&CameraEntry>) -> Option<f64> {
    let t = gt.pose.t_mm;
    if t.length() <= 0.0 {
        return None;
    }
    let (to_camera, up) = match camera.and_then(|c| c.cam_w2c) {
        Some(w2c) => {
            let c2w = w2c.inverse();
            let object = c2w.transform_point(t);
            let camera = c2w.transform_point(DVec3::ZERO);
            (camera - object, DVec3::Z)
        }
        None => (-t, gt.pose.transform_vector(DVec3::Z)),
    };
    let s = to_camera.normalize().dot(up.normalize()).clamp(-1.0, 1.0);
    Some(s.asin().to_degrees())
}

/// Where the report went and what it counted.
#[derive(Debug, Clone)]
pub struct DatasetReport {
    pub index: PathBuf,
    pub stats: DatasetStats,
    pub frames_shown: usize,
}

/// Writes the report of the BOP split in `split_dir` into `out` (see the module
/// documentation).
pub fn write_dataset_report(
    split_dir: &Path,
    out: &Path,
    options: &DatasetReportOptions,
) -> Result<DatasetReport> {
    let scenes = open_scenes(&BopSplit::open(split_dir)?)?;
    let stats = DatasetStats::of_scenes(&scenes);
    if stats.frames == 0 {
        return Err(Error::Invalid(format!(
            "{}: the split holds no frames; expected scenes with scene_gt.json",
            split_dir.display()
        )));
    }
    let name = |id: u32| {
        options
            .names
            .get(&id)
            .map_or_else(|| format!("obj {id}"), |n| format!("{n} ({id})"))
    };
    let mut files = vec![(
        "dataset.svg".to_string(),
        figures(&stats, &name)?.into_bytes(),
    )];

    let frames: Vec<(&BopScene, u32)> = scenes
        .iter()
        .flat_map(|scene| scene.image_ids().into_iter().map(move |im| (scene, im)))
        .collect();
    let shown = spread(&frames, options.max_frames);
    let drawn: Vec<Result<(Card, Files)>> = shown
        .par_iter()
        .map(|&(scene, im_id)| frame_card(scene, im_id, options, &name))
        .collect();
    let mut cards = Vec::with_capacity(drawn.len());
    for d in drawn {
        let (card, thumbs) = d?;
        cards.push(card);
        files.extend(thumbs);
    }

    let title = format!("Dataset {}", short_name(split_dir));
    let mut page = Page::new(&title);
    page.table(
        &["frames", "instances", "objects", "mean visible fraction"],
        &[vec![
            stats.frames.to_string(),
            stats.instances.to_string(),
            stats.per_object.len().to_string(),
            mean(&stats.visib_fract).map_or("-".into(), |m| format!("{m:.3}")),
        ]],
    );
    page.heading(2, "Distributions");
    page.figure(
        "dataset.svg",
        "Visible fraction per instance, instances per frame, camera distance and elevation \
         per instance, instances per object.",
    );
    let rows: Vec<Vec<String>> = stats
        .per_object
        .iter()
        .map(|(&id, &n)| vec![name(id), n.to_string()])
        .collect();
    page.table(&["object", "instances"], &rows);
    page.heading(2, "Frames");
    page.note(&format!(
        "{} of {} frames, spread evenly over the split: RGB with the ground-truth axes (x red, \
         y green, z blue), depth (near bright, far dark, no measurement black), visible masks.",
        shown.len(),
        stats.frames
    ));
    let filter: Vec<(String, String)> = stats
        .per_object
        .keys()
        .map(|&id| (format!("obj-{id}"), name(id)))
        .collect();
    page.grid(&cards, Some(&filter), false);
    let index = write_report(out, &page, &files)?;
    Ok(DatasetReport {
        index,
        stats,
        frames_shown: shown.len(),
    })
}

/// The split a user names: `path` itself when it holds scene folders, else the split
/// `split` (or the only one) of the dataset root `path`. Returns the split folder and the
/// dataset's `models` folder when there is one beside it.
pub fn resolve_split(path: &Path, split: Option<&str>) -> Result<(PathBuf, Option<PathBuf>)> {
    let is_split = !BopSplit::open(path)?.scene_ids()?.is_empty();
    let split_dir = if is_split {
        path.to_path_buf()
    } else {
        let names = scenes::bop::BopDataset::open(path)?.split_names()?;
        match (split, names.as_slice()) {
            (Some(name), _) if names.iter().any(|n| n == name) => path.join(name),
            (Some(name), _) => {
                return Err(Error::Invalid(format!(
                    "{}: no split {name:?}; the dataset holds {names:?}",
                    path.display()
                )));
            }
            (None, [only]) => path.join(only),
            (None, _) => {
                return Err(Error::Invalid(format!(
                    "{}: expected a split folder, or a dataset with one split; it holds \
                     {names:?} (choose one with --split)",
                    path.display()
                )));
            }
        }
    };
    let models = split_dir
        .parent()
        .map(|root| root.join("models"))
        .filter(|m| m.join("models_info.json").is_file());
    Ok((split_dir, models))
}

/// The names and diameters of a models folder's objects, for legends and axes.
pub fn object_labels(models: &Path) -> Result<(BTreeMap<u32, String>, BTreeMap<u32, f64>)> {
    let options = scenes::catalogue::CatalogueOptions {
        mesh: scenes::LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    };
    Ok(catalogue_labels(&scenes::Catalogue::load(
        models, &options,
    )?))
}

/// The names and diameters of `catalogue`'s objects, for legends and axes.
pub fn catalogue_labels(
    catalogue: &scenes::Catalogue,
) -> (BTreeMap<u32, String>, BTreeMap<u32, f64>) {
    let mut names = BTreeMap::new();
    let mut diameters = BTreeMap::new();
    for id in catalogue.ids() {
        if let Some(model) = catalogue.get(id) {
            names.insert(id, model.name.clone());
            diameters.insert(id, model.info.diameter_mm);
        }
    }
    (names, diameters)
}

/// Up to `max` items of `all`, evenly spaced from the first.
fn spread<T: Copy>(all: &[T], max: usize) -> Vec<T> {
    if all.len() <= max {
        return all.to_vec();
    }
    (0..max).map(|i| all[i * all.len() / max]).collect()
}

fn mean(values: &[f64]) -> Option<f64> {
    (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
}

/// The last two components of `dir` (`train/train_pbr`), the way a user names a split.
pub fn short_name(dir: &Path) -> String {
    let parts: Vec<String> = dir
        .components()
        .rev()
        .take(2)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.into_iter().rev().collect::<Vec<_>>().join("/")
}

fn figures(stats: &DatasetStats, name: &dyn Fn(u32) -> String) -> Result<String> {
    let max_per_frame = stats.instances_per_frame.iter().copied().max().unwrap_or(0);
    let per_frame: Vec<f64> = stats
        .instances_per_frame
        .iter()
        .map(|&n| n as f64)
        .collect();
    let (d_lo, d_hi) = stats
        .distance_mm
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| {
            (lo.min(d), hi.max(d))
        });
    let d_lo = if d_lo.is_finite() {
        (d_lo / 100.0).floor() * 100.0
    } else {
        0.0
    };
    let d_hi = ((d_hi / 100.0).ceil() * 100.0).max(d_lo + 100.0);
    let plots = vec![
        Plot::Histogram(Histogram::of(
            "visible fraction (visib_fract)",
            "visible fraction",
            &stats.visib_fract,
            0.0,
            1.0,
            20,
        )),
        Plot::Histogram(Histogram::of(
            "instances per frame",
            "instances",
            &per_frame,
            -0.5,
            max_per_frame as f64 + 0.5,
            max_per_frame + 1,
        )),
        Plot::Histogram(Histogram::of(
            "camera distance",
            "distance to the instance (mm)",
            &stats.distance_mm,
            d_lo,
            d_hi,
            20,
        )),
        Plot::Histogram(Histogram::of(
            "camera elevation",
            "elevation above the support plane (degrees)",
            &stats.elevation_deg,
            if stats.elevation_deg.iter().any(|&e| e < 0.0) {
                -90.0
            } else {
                0.0
            },
            90.0,
            18,
        )),
        Plot::Bars(Bars {
            title: "instances per object".into(),
            y_label: "instances".into(),
            bars: stats
                .per_object
                .iter()
                .map(|(&id, &n)| (name(id), n as f64))
                .collect(),
        }),
    ];
    figure_svg(&plots, 2)
}

/// Files of a report folder: name and bytes.
type Files = Vec<(String, Vec<u8>)>;

fn frame_card(
    scene: &BopScene,
    im_id: u32,
    options: &DatasetReportOptions,
    name: &(dyn Fn(u32) -> String + Sync),
) -> Result<(Card, Files)> {
    let scene_id = scene.scene_id();
    let rgb = scene.load_rgb(im_id)?;
    let gts = scene.gt(im_id);
    let mut with_axes = rgb.clone();
    let k = scene
        .camera(im_id)
        .and_then(|c| c.intrinsics(rgb.width(), rgb.height()));
    if let Some(k) = k {
        for gt in gts {
            let length = options
                .diameters_mm
                .get(&gt.obj_id)
                .map_or(50.0, |d| d / 2.0);
            thumbs::draw_axes(&mut with_axes, &k, &gt.pose, length);
        }
    }
    let depth = scene
        .load_depth_mm(im_id)
        .ok()
        .map(|d| thumbs::depth_colour(&d));
    let mut masks = Vec::new();
    for (gt_id, gt) in gts.iter().enumerate() {
        if let Ok(mask) = scene.load_mask_visib(im_id, gt_id) {
            masks.push((gt.obj_id, mask));
        }
    }
    let stem = format!("thumbs/{scene_id:06}_{im_id:06}");
    let mut files = vec![(
        format!("{stem}_rgb.jpg"),
        thumbs::jpeg_thumbnail(&with_axes, options.thumb_width)?,
    )];
    if let Some(depth) = depth {
        files.push((
            format!("{stem}_depth.jpg"),
            thumbs::jpeg_thumbnail(&depth, options.thumb_width)?,
        ));
    }
    if !masks.is_empty() {
        files.push((
            format!("{stem}_masks.jpg"),
            thumbs::jpeg_thumbnail(&thumbs::masks_over(&rgb, &masks), options.thumb_width)?,
        ));
    }
    let infos = scene.gt_info(im_id);
    let objects: Vec<String> = gts
        .iter()
        .enumerate()
        .map(|(i, gt)| match infos.and_then(|v| v.get(i)) {
            Some(info) => format!("{} visible {:.2}", name(gt.obj_id), info.visib_fract),
            None => name(gt.obj_id),
        })
        .collect();
    let card = Card {
        pictures: files
            .iter()
            .map(|(src, _)| Picture {
                src: src.clone(),
                alt: src.clone(),
            })
            .collect(),
        caption: format!("scene {scene_id}, image {im_id}: {}", objects.join(", ")),
        tags: gts.iter().map(|g| format!("obj-{}", g.obj_id)).collect(),
    };
    Ok((card, files))
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::geometry::Pose;

    #[test]
    fn elevation_of_a_camera_straight_above_is_90_degrees() {
        // Upright object 1 m in front of a camera looking straight down: the camera's z is
        // the world's -z, so the object's z axis points back at the camera.
        let down = scenes::glam::DMat3::from_cols(DVec3::X, -DVec3::Y, -DVec3::Z);
        let gt = GtEntry {
            obj_id: 1,
            pose: Pose::new(down, DVec3::new(0.0, 0.0, 1000.0)),
        };
        let e = elevation_deg(&gt, None).unwrap();
        assert!((e - 90.0).abs() < 1e-9, "{e}");
        // Seen from the side at the object's height: 0.
        let side = scenes::glam::DMat3::from_cols(DVec3::X, -DVec3::Z, DVec3::Y);
        let gt = GtEntry {
            obj_id: 1,
            pose: Pose::new(side, DVec3::new(0.0, 0.0, 1000.0)),
        };
        assert!(elevation_deg(&gt, None).unwrap().abs() < 1e-9);
    }

    /// A dataset root holding `splits`, each with one scene of one 64x48 image showing
    /// objects 1 and 2 (object 2 half hidden).
    fn hand_made(root: &Path, splits: &[&str]) {
        use scenes::bop::{self, GtInfo, layout};
        let k = scenes::Intrinsics {
            fx: 60.0,
            fy: 60.0,
            cx: 32.0,
            cy: 24.0,
            width: 64,
            height: 48,
        };
        std::fs::create_dir_all(root).unwrap();
        let camera = bop::DatasetCamera::from_intrinsics(&k, 1.0)
            .to_json()
            .unwrap();
        std::fs::write(root.join(layout::CAMERA_JSON), camera).unwrap();
        for split in splits {
            let scene = root.join(split).join("000000");
            for sub in ["rgb", "depth", "mask_visib"] {
                std::fs::create_dir_all(scene.join(sub)).unwrap();
            }
            let pose = |x: f64| Pose::new(scenes::glam::DMat3::IDENTITY, DVec3::new(x, 0.0, 800.0));
            let gts = BTreeMap::from([(
                0u32,
                vec![
                    GtEntry {
                        obj_id: 1,
                        pose: pose(-50.0),
                    },
                    GtEntry {
                        obj_id: 2,
                        pose: pose(50.0),
                    },
                ],
            )]);
            let info = |visib: u64| GtInfo {
                bbox_obj: [0, 0, 10, 10],
                bbox_visib: [0, 0, 10, 10],
                px_count_all: 100,
                px_count_valid: 100,
                px_count_visib: visib,
                visib_fract: visib as f64 / 100.0,
            };
            let infos = BTreeMap::from([(0u32, vec![info(100), info(50)])]);
            let cameras = BTreeMap::from([(0u32, bop::CameraEntry::new(&k, 1.0))]);
            std::fs::write(
                scene.join(layout::SCENE_GT_JSON),
                bop::scene_gt_to_json(&gts).unwrap(),
            )
            .unwrap();
            std::fs::write(
                scene.join(layout::SCENE_GT_INFO_JSON),
                bop::scene_gt_info_to_json(&infos).unwrap(),
            )
            .unwrap();
            std::fs::write(
                scene.join(layout::SCENE_CAMERA_JSON),
                bop::scene_camera_to_json(&cameras).unwrap(),
            )
            .unwrap();
            let rgb = image::RgbImage::from_pixel(64, 48, image::Rgb([90, 120, 150]));
            bop::images::write_rgb(
                &layout::rgb_path(&scene, 0, "png"),
                &rgb,
                bop::RgbFormat::Png,
            )
            .unwrap();
            let depth = bop::DepthMm::from_pixel(64, 48, image::Luma([800.0]));
            bop::images::write_depth(&layout::depth_path(&scene, 0), &depth, 1.0).unwrap();
            let mask = image::GrayImage::from_fn(64, 48, |x, _| {
                image::Luma([if x < 20 { 255 } else { 0 }])
            });
            bop::images::write_mask(&layout::mask_visib_path(&scene, 0, 0), &mask).unwrap();
            bop::images::write_mask(&layout::mask_visib_path(&scene, 0, 1), &mask).unwrap();
        }
    }

    #[test]
    fn a_hand_made_split_is_found_counted_and_drawn() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("ds");
        hand_made(&root, &["train_pbr"]);
        let (split, models) = resolve_split(&root, None).unwrap();
        assert_eq!(split, root.join("train_pbr"));
        assert_eq!(models, None);
        assert_eq!(resolve_split(&split, None).unwrap().0, split);
        assert!(
            resolve_split(&root, Some("test"))
                .unwrap_err()
                .to_string()
                .contains("no split")
        );

        let out = tmp.path().join("report");
        let mut options = DatasetReportOptions::default();
        options.names.insert(1, "<ape>".into());
        let report = write_dataset_report(&split, &out, &options).unwrap();
        let s = &report.stats;
        assert_eq!((s.frames, s.instances), (1, 2));
        assert_eq!(s.visib_fract, vec![1.0, 0.5]);
        assert_eq!(s.per_object, BTreeMap::from([(1, 1), (2, 1)]));
        assert_eq!(s.instances_per_frame, vec![2]);
        assert!((s.distance_mm[0] - (800.0f64.powi(2) + 50.0f64.powi(2)).sqrt()).abs() < 1e-9);
        for file in [
            "dataset.svg",
            "thumbs/000000_000000_rgb.jpg",
            "thumbs/000000_000000_depth.jpg",
            "thumbs/000000_000000_masks.jpg",
        ] {
            assert!(out.join(file).is_file(), "{file}");
        }
        let html = std::fs::read_to_string(&report.index).unwrap();
        assert!(html.contains("&lt;ape&gt; (1)") && !html.contains("<ape>"));
        assert!(html.contains("data-tags=\" obj-1 obj-2 \""), "{html}");

        // Two splits: the user must choose.
        hand_made(&root, &["test"]);
        let err = resolve_split(&root, None).unwrap_err().to_string();
        assert!(err.contains("--split"), "{err}");
        assert_eq!(
            resolve_split(&root, Some("test")).unwrap().0,
            root.join("test")
        );
    }

    #[test]
    fn spread_keeps_the_first_and_spaces_the_rest() {
        let all: Vec<u32> = (0..10).collect();
        assert_eq!(spread(&all, 4), vec![0, 2, 5, 7]);
        assert_eq!(spread(&all, 20).len(), 10);
    }
}
