//! BOP dataset I/O: write -> read round trips, bop_toolkit's JSON layout, the real LM-O
//! files, gt_info rules, bad input and interrupted frames.

mod common;

use std::collections::BTreeMap;
use std::path::Path;

use glam::DVec3;
use image::{GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::bop::{
    self, BopDataset, BopSplit, CameraEntry, DatasetCamera, DepthMm, FrameAnnotations, FrameImages,
    GtEntry, GtInfo, RgbFormat, SplitWriter, WriterOptions,
};
use scenes::{Pose, Quaternion};

const W: u32 = 64;
const H: u32 = 48;
const DEPTH_SCALE: f64 = 0.1;

fn camera() -> DatasetCamera {
    DatasetCamera {
        cx: 31.7,
        cy: 23.25,
        fx: 70.123456789,
        fy: 71.5,
        width: W,
        height: H,
        depth_scale: DEPTH_SCALE,
    }
}

/// A random frame: noise RGB, depth in 300..2000 mm with some holes, rectangular masks.
struct Frame {
    rgb: RgbImage,
    depth: DepthMm,
    masks: Vec<GrayImage>,
    visib: Vec<GrayImage>,
    ann: FrameAnnotations,
}

fn random_pose(rng: &mut ChaCha8Rng) -> Pose {
    let q = Quaternion::new(
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
        rng.random::<f64>() - 0.5,
    )
    .normalized();
    let t = DVec3::new(
        rng.random_range(-200.0..200.0),
        rng.random_range(-150.0..150.0),
        rng.random_range(400.0..1500.0),
    );
    Pose::from_quaternion(q, t)
}

fn random_frame(rng: &mut ChaCha8Rng, n_obj: usize) -> Frame {
    let rgb = RgbImage::from_fn(W, H, |_, _| Rgb([rng.random(), rng.random(), rng.random()]));
    let depth = DepthMm::from_fn(W, H, |_, _| {
        Luma([if rng.random::<f32>() < 0.1 {
            0.0
        } else {
            rng.random_range(300.0..2000.0)
        }])
    });
    let mut masks = Vec::new();
    let mut visib = Vec::new();
    let mut gt = Vec::new();
    let mut gt_info = Vec::new();
    for _ in 0..n_obj {
        let (x0, y0) = (rng.random_range(0..W - 10), rng.random_range(0..H - 10));
        let (x1, y1) = (x0 + rng.random_range(1..10), y0 + rng.random_range(1..10));
        let m = GrayImage::from_fn(W, H, |x, y| {
            Luma([if (x0..x1).contains(&x) && (y0..y1).contains(&y) {
                255
            } else {
                0
            }])
        });
        let v = GrayImage::from_fn(W, H, |x, y| {
            Luma([if m.get_pixel(x, y)[0] != 0 && x % 3 != 0 {
                255
            } else {
                0
            }])
        });
        gt_info.push(GtInfo::compute(&m, (0, 0), &v, &depth).unwrap());
        gt.push(GtEntry {
            obj_id: rng.random_range(1..22),
            pose: random_pose(rng),
        });
        masks.push(m);
        visib.push(v);
    }
    let mut cam = CameraEntry::new(&camera().intrinsics(), DEPTH_SCALE);
    cam.cam_w2c = Some(random_pose(rng));
    Frame {
        rgb,
        depth,
        masks,
        visib,
        ann: FrameAnnotations {
            camera: cam,
            gt,
            gt_info,
        },
    }
}

fn images(f: &Frame) -> FrameImages<'_> {
    FrameImages {
        rgb: &f.rgb,
        rgb_linear: None,
        depth_mm: Some(&f.depth),
        masks: &f.masks,
        masks_visib: &f.visib,
    }
}

fn png_options() -> WriterOptions {
    WriterOptions {
        rgb: RgbFormat::Png,
        ..WriterOptions::default()
    }
}

/// Scene 0 with images 0, 1, 2; scene 7 with 5, 10, 11 (10 sorts before 5 as a string).
const SCENES: [(u32, [u32; 3]); 2] = [(0, [0, 1, 2]), (7, [5, 10, 11])];

fn write_split(root: &Path, seed: u64) -> BTreeMap<(u32, u32), Frame> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut w = SplitWriter::create(root, "train_pbr", camera(), png_options()).unwrap();
    let mut frames = BTreeMap::new();
    for (scene, ims) in SCENES {
        for im in ims {
            let f = random_frame(&mut rng, 1 + (im as usize % 3));
            w.write_frame(scene, im, &images(&f), f.ann.clone())
                .unwrap();
            frames.insert((scene, im), f);
        }
        w.finish_scene(scene).unwrap();
    }
    w.finish().unwrap();
    frames
}

fn bits(p: &Pose) -> Vec<u64> {
    p.r_row_major()
        .iter()
        .chain(p.t_mm.to_array().iter())
        .map(|v| v.to_bits())
        .collect()
}

#[test]
fn round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let frames = write_split(dir.path(), 42);
    let ds = BopDataset::open(dir.path()).unwrap();
    assert_eq!(*ds.camera(), camera());
    assert_eq!(ds.split_names().unwrap(), vec!["train_pbr".to_string()]);
    let split = ds.split("train_pbr").unwrap();
    assert_eq!(split.scene_ids().unwrap(), vec![0, 7]);
    for (scene_id, ims) in SCENES {
        let scene = split.scene(scene_id).unwrap();
        assert_eq!(scene.image_ids(), ims.to_vec());
        for im in ims {
            let f = &frames[&(scene_id, im)];
            let cam = scene.camera(im).unwrap();
            assert_eq!(cam.cam_k, f.ann.camera.cam_k);
            assert_eq!(cam.depth_scale, DEPTH_SCALE);
            assert_eq!(
                bits(&cam.cam_w2c.unwrap()),
                bits(&f.ann.camera.cam_w2c.unwrap())
            );
            let gt = scene.gt(im);
            assert_eq!(gt.len(), f.ann.gt.len());
            for (a, b) in gt.iter().zip(&f.ann.gt) {
                assert_eq!(a.obj_id, b.obj_id);
                assert_eq!(bits(&a.pose), bits(&b.pose), "pose not bit-exact");
            }
            assert_eq!(scene.gt_info(im).unwrap(), f.ann.gt_info.as_slice());
            assert_eq!(scene.load_rgb(im).unwrap(), f.rgb);
            let depth = scene.load_depth_mm(im).unwrap();
            for (x, y, d) in depth.enumerate_pixels() {
                let orig = f.depth.get_pixel(x, y)[0];
                if orig == 0.0 {
                    assert_eq!(d[0], 0.0);
                } else {
                    let err = (d[0] - orig).abs();
                    assert!(err <= 0.05 + 1e-3, "depth {orig} read as {}", d[0]);
                }
            }
            for gt_id in 0..gt.len() {
                assert_eq!(scene.load_mask(im, gt_id).unwrap(), f.masks[gt_id]);
                assert_eq!(scene.load_mask_visib(im, gt_id).unwrap(), f.visib[gt_id]);
            }
        }
    }
}

#[test]
fn depth_is_quantised_and_capped() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.png");
    let depth = DepthMm::from_fn(4, 1, |x, _| {
        Luma([[0.0, 123.456, 1e9, f32::NAN][x as usize]])
    });
    bop::images::write_depth(&p, &depth, 0.1).unwrap();
    let raw = image::open(&p).unwrap();
    let raw = raw.as_luma16().expect("16-bit grey");
    assert_eq!(raw.as_raw(), &vec![0, 1235, 65535, 0]);
    let back = bop::images::read_depth_mm(&p, 0.1, Some((4, 1))).unwrap();
    assert_eq!(back.get_pixel(1, 0)[0], 1235.0f32 * 0.1f32);
}

#[test]
fn jpeg_rgb_loads_close_to_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let mut w =
        SplitWriter::create(dir.path(), "train_pbr", camera(), WriterOptions::default()).unwrap();
    // A smooth image, so quality 95 keeps it within a few levels.
    let rgb = RgbImage::from_fn(W, H, |x, y| Rgb([(x * 3) as u8, (y * 4) as u8, 128]));
    let depth = DepthMm::from_pixel(W, H, Luma([500.0]));
    let f = FrameImages {
        rgb: &rgb,
        rgb_linear: None,
        depth_mm: Some(&depth),
        masks: &[],
        masks_visib: &[],
    };
    let ann = FrameAnnotations {
        camera: CameraEntry::new(&camera().intrinsics(), DEPTH_SCALE),
        gt: vec![],
        gt_info: vec![],
    };
    w.write_frame(3, 0, &f, ann).unwrap();
    assert!(dir.path().join("train_pbr/000003/rgb/000000.jpg").is_file());
    let scene = BopSplit::open(&dir.path().join("train_pbr"))
        .unwrap()
        .scene(3)
        .unwrap();
    let back = scene.load_rgb(0).unwrap();
    let max_diff = back
        .as_raw()
        .iter()
        .zip(rgb.as_raw())
        .map(|(a, b)| a.abs_diff(*b))
        .max()
        .unwrap();
    assert!(max_diff <= 8, "JPEG differs by {max_diff}");
    assert_eq!(
        w.completed_frames(3)
            .unwrap()
            .into_iter()
            .collect::<Vec<_>>(),
        vec![0]
    );
}

#[test]
fn json_layout_matches_bop_toolkit_save_json() {
    let dir = tempfile::tempdir().unwrap();
    write_split(dir.path(), 7);
    let cam = std::fs::read_to_string(dir.path().join("camera.json")).unwrap();
    assert_eq!(
        cam,
        "{\n  \"cx\": 31.7,\n  \"cy\": 23.25,\n  \"depth_scale\": 0.1,\n  \"fx\": 70.123456789,\n  \
         \"fy\": 71.5,\n  \"height\": 48,\n  \"width\": 64\n}"
    );
    let scene = dir.path().join("train_pbr/000007");
    let gt = std::fs::read_to_string(scene.join("scene_gt.json")).unwrap();
    assert!(gt.starts_with("{\n  \"5\": [{\"cam_R_m2c\": ["), "{gt}");
    assert!(gt.ends_with("}]\n}"), "no trailing newline, as save_json");
    let lines: Vec<&str> = gt.lines().collect();
    assert_eq!(lines.len(), 3 + 2, "one line per image");
    let keys: Vec<&str> = lines[1..4]
        .iter()
        .map(|l| l.trim_start().split('"').nth(1).unwrap())
        .collect();
    assert_eq!(keys, ["5", "10", "11"], "numeric key order");
    assert!(lines[1].ends_with("],") && lines[2].ends_with("],") && lines[3].ends_with(']'));
    assert!(lines[1].contains("], \"cam_t_m2c\": [") && lines[1].contains("], \"obj_id\": "));
    let sc = std::fs::read_to_string(scene.join("scene_camera.json")).unwrap();
    assert!(sc.starts_with("{\n  \"5\": {\"cam_K\": [70.123456789, 0.0, 31.7, 0.0, 71.5, 23.25, 0.0, 0.0, 1.0], \"cam_R_w2c\": ["), "{sc}");
    let info = std::fs::read_to_string(scene.join("scene_gt_info.json")).unwrap();
    assert!(info.starts_with("{\n  \"5\": [{\"bbox_obj\": ["), "{info}");
    assert!(info.contains("\"px_count_all\": ") && info.contains("\"visib_fract\": "));
}

#[test]
fn real_lmo_reads_and_rewrites_byte_identically() {
    let Some(root) = common::shared("real/lmo") else {
        return;
    };
    let ds = BopDataset::open(&root).unwrap();
    let c = ds.camera();
    assert_eq!(
        (c.fx, c.cy, c.width, c.height, c.depth_scale),
        (572.4114, 242.04899, 640, 480, 1.0)
    );
    assert_eq!(ds.split_names().unwrap(), vec!["test".to_string()]);
    let split = ds.split("test").unwrap();
    assert_eq!(split.scene_ids().unwrap(), vec![2]);
    let scene = split.scene(2).unwrap();
    assert_eq!(scene.image_ids(), vec![3, 8, 17, 27, 36]);
    for im in scene.image_ids() {
        let ids: Vec<u32> = scene.gt(im).iter().map(|g| g.obj_id).collect();
        assert_eq!(ids, [1, 5, 6, 8, 9, 10, 11, 12]);
        assert_eq!(scene.gt_info(im).unwrap().len(), 8);
    }
    let first = scene.gt(3)[0].pose;
    assert_eq!(
        first.t_mm.to_array(),
        [161.68945982, -113.74032768, 1112.83112737]
    );
    assert_eq!(first.r_row_major()[1], 0.47867615);
    let info = scene.gt_info(3).unwrap()[0];
    assert_eq!(
        (info.bbox_obj, info.px_count_all, info.px_count_visib),
        ([388, 164, 34, 45], 1127, 225)
    );
    assert_eq!(scene.camera(17).unwrap().cam_k[4], 573.57043);
    let rgb = scene.load_rgb(3).unwrap();
    assert_eq!(rgb.dimensions(), (640, 480));

    // Our writer reproduces the real files byte for byte: the layout is save_json's.
    let dir = scene.dir();
    let text = |n: &str| std::fs::read_to_string(dir.join(n)).unwrap();
    assert_eq!(
        bop::scene_gt_to_json(scene.gts()).unwrap(),
        text("scene_gt.json")
    );
    assert_eq!(
        bop::scene_camera_to_json(scene.cameras()).unwrap(),
        text("scene_camera.json")
    );
    assert_eq!(
        bop::scene_gt_info_to_json(scene.gt_infos().unwrap()).unwrap(),
        text("scene_gt_info.json")
    );
    // This camera.json was saved with Windows line ends; the content is otherwise the same.
    let cam_text = std::fs::read_to_string(root.join("camera.json")).unwrap();
    assert_eq!(
        ds.camera().to_json().unwrap(),
        cam_text.replace("\r\n", "\n")
    );
}

fn gray(w: u32, h: u32, on: &[(u32, u32)]) -> GrayImage {
    GrayImage::from_fn(w, h, |x, y| {
        Luma([if on.contains(&(x, y)) { 255 } else { 0 }])
    })
}

#[test]
fn gt_info_follows_bop_rules() {
    let depth = DepthMm::from_fn(8, 6, |x, _| Luma([if x == 5 { 0.0 } else { 700.0 }]));
    // One pixel: the box has zero width and height.
    let one = gray(8, 6, &[(3, 2)]);
    let i = GtInfo::compute(&one, (0, 0), &one, &depth).unwrap();
    assert_eq!(i.bbox_obj, [3, 2, 0, 0]);
    assert_eq!(i.bbox_visib, [3, 2, 0, 0]);
    assert_eq!(
        (i.px_count_all, i.px_count_valid, i.px_count_visib),
        (1, 1, 1)
    );
    assert_eq!(i.visib_fract, 1.0);

    // Silhouette on a 3x canvas, partly left of the image; half of it visible; one pixel
    // over a depth hole.
    let canvas = gray(24, 18, &[(6, 7), (7, 7), (8, 7), (13, 8)]);
    let visib = gray(8, 6, &[(0, 1)]);
    let i = GtInfo::compute(&canvas, (8, 6), &visib, &depth).unwrap();
    assert_eq!(i.bbox_obj, [-2, 1, 7, 1], "unclipped, max - min");
    assert_eq!(i.bbox_visib, [0, 1, 0, 0]);
    assert_eq!(
        (i.px_count_all, i.px_count_valid, i.px_count_visib),
        (4, 1, 1)
    );
    assert_eq!(i.visib_fract, 0.25);

    // Nothing visible: both boxes are -1s even though the silhouette exists.
    let empty = gray(8, 6, &[]);
    let i = GtInfo::compute(&one, (0, 0), &empty, &depth).unwrap();
    assert_eq!((i.bbox_obj, i.bbox_visib), ([-1; 4], [-1; 4]));
    assert_eq!((i.px_count_all, i.visib_fract), (1, 0.0));
    // No silhouette at all: visib_fract is 0, not NaN.
    let i = GtInfo::compute(&empty, (0, 0), &empty, &depth).unwrap();
    assert_eq!(
        (i.px_count_all, i.visib_fract, i.bbox_obj),
        (0, 0.0, [-1; 4])
    );
    assert_eq!(bop::bbox_xywh([]), [-1; 4]);
    assert_eq!(bop::visib_fract(3, 4), 0.75);

    // The canvas must contain the image.
    assert!(GtInfo::compute(&one, (1, 0), &one, &depth).is_err());
}

fn err_text<T: std::fmt::Debug>(r: scenes::Result<T>) -> String {
    r.expect_err("expected an error").to_string()
}

/// A one-image scene folder with the given JSON texts.
fn scene_with(dir: &Path, camera: &str, gt: &str) -> std::path::PathBuf {
    let scene = dir.join("test/000001");
    std::fs::create_dir_all(&scene).unwrap();
    std::fs::write(scene.join("scene_camera.json"), camera).unwrap();
    std::fs::write(scene.join("scene_gt.json"), gt).unwrap();
    scene
}

const GOOD_CAM: &str =
    r#"{"0": {"cam_K": [1, 0, 2, 0, 1, 2, 0, 0, 1], "depth_scale": 1.0, "view_level": 3}}"#;
const GOOD_GT: &str =
    r#"{"0": [{"obj_id": 1, "cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0, 0, 100]}]}"#;

#[test]
fn bad_input_gives_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let split = dir.path().join("test");
    // Sanity: the good files read, ignoring the unknown `view_level`.
    scene_with(dir.path(), GOOD_CAM, GOOD_GT);
    let s = BopSplit::open(&split).unwrap().scene(1).unwrap();
    assert_eq!(s.gt(0)[0].pose.t_mm.z, 100.0);

    scene_with(
        dir.path(),
        GOOD_CAM,
        "{\n  \"0\": [{\"obj_id\": 1,\n  oops}]\n}",
    );
    let e = err_text(BopSplit::open(&split).unwrap().scene(1));
    assert!(e.contains("scene_gt.json") && e.contains("line 3"), "{e}");

    scene_with(
        dir.path(),
        GOOD_CAM,
        r#"{"0": [{"cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0,0,1]}]}"#,
    );
    let e = err_text(BopSplit::open(&split).unwrap().scene(1));
    assert!(
        e.contains("scene_gt.json: image \"0\", entry 0, field \"obj_id\": missing"),
        "{e}"
    );

    scene_with(
        dir.path(),
        GOOD_CAM,
        r#"{"0": [], "3": [{"obj_id": 1, "cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0,0,1]}, {"obj_id": 2, "cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [0,0]}]}"#,
    );
    let e = err_text(BopSplit::open(&split).unwrap().scene(1));
    assert!(
        e.contains(
            "scene_gt.json: image \"3\", entry 1, field \"cam_t_m2c\": expected 3 numbers, found 2"
        ),
        "{e}"
    );

    scene_with(
        dir.path(),
        r#"{"0": {"cam_K": [1, 0, 2, 0, 1, 2, 0, 0], "depth_scale": 1.0}}"#,
        GOOD_GT,
    );
    let e = err_text(BopSplit::open(&split).unwrap().scene(1));
    assert!(
        e.contains("scene_camera.json: image \"0\", field \"cam_K\": expected 9 numbers, found 8"),
        "{e}"
    );

    scene_with(
        dir.path(),
        r#"{"x1": {"cam_K": [1, 0, 2, 0, 1, 2, 0, 0, 1], "depth_scale": 1.0}}"#,
        GOOD_GT,
    );
    let e = err_text(BopSplit::open(&split).unwrap().scene(1));
    assert!(
        e.contains("image \"x1\"") && e.contains("decimal image id"),
        "{e}"
    );

    let e = err_text(BopSplit::open(&dir.path().join("no_such_split")));
    assert!(e.contains("no_such_split") && e.contains("split"), "{e}");
    let e = err_text(BopSplit::open(&split).unwrap().scene(9));
    assert!(e.contains("000009"), "{e}");
    let e = err_text(BopDataset::open(&dir.path().join("nowhere")));
    assert!(e.contains("camera.json"), "{e}");
}

#[test]
fn bad_depth_png_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("d.png");
    // 8-bit instead of 16-bit.
    GrayImage::from_pixel(W, H, Luma([7])).save(&p).unwrap();
    let e = err_text(bop::images::read_depth_mm(&p, 1.0, Some((W, H))));
    assert!(e.contains("d.png") && e.contains("16-bit"), "{e}");
    // Right bit depth, wrong size.
    ImageBuffer::<Luma<u16>, Vec<u16>>::from_pixel(W, H - 1, Luma([7]))
        .save(&p)
        .unwrap();
    let e = err_text(bop::images::read_depth_mm(&p, 1.0, Some((W, H))));
    assert!(
        e.contains("d.png") && e.contains("expected 64x48") && e.contains("found 64x47"),
        "{e}"
    );
    // Not a PNG at all.
    std::fs::write(&p, b"not a png").unwrap();
    let e = err_text(bop::images::read_depth_mm(&p, 1.0, None));
    assert!(e.contains("d.png"), "{e}");
}

#[test]
fn writer_rejects_inconsistent_frames() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut w = SplitWriter::create(dir.path(), "train_pbr", camera(), png_options()).unwrap();
    let f = random_frame(&mut rng, 2);
    let small = RgbImage::new(W - 1, H);
    let bad = FrameImages {
        rgb: &small,
        rgb_linear: None,
        ..images(&f)
    };
    let e = err_text(w.write_frame(0, 0, &bad, f.ann.clone()));
    assert!(e.contains("rgb is 63x48, expected 64x48"), "{e}");
    let mut ann = f.ann.clone();
    ann.gt[1].pose.t_mm.x = f64::NAN;
    let e = err_text(w.write_frame(0, 0, &images(&f), ann));
    assert!(e.contains("entry 1") && e.contains("cam_t_m2c"), "{e}");
    let e = err_text(w.write_frame(
        0,
        0,
        &FrameImages {
            masks: &f.masks[..1],
            ..images(&f)
        },
        f.ann.clone(),
    ));
    assert!(e.contains("1 masks for 2"), "{e}");
    // A different camera for the same dataset is refused.
    let mut other = camera();
    other.fx += 1.0;
    assert!(SplitWriter::create(dir.path(), "val", other, png_options()).is_err());
    assert!(w.completed_frames(0).unwrap().is_empty());
}

#[test]
fn interrupted_frames_are_not_complete_and_are_redone() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let frames: Vec<Frame> = (0..4).map(|_| random_frame(&mut rng, 2)).collect();
    let scene = dir.path().join("train_pbr/000000");
    {
        let mut w = SplitWriter::create(dir.path(), "train_pbr", camera(), png_options()).unwrap();
        for (im, f) in frames.iter().enumerate().take(3) {
            w.write_frame(0, im as u32, &images(f), f.ann.clone())
                .unwrap();
        }
        // Frame 3: images written, then "killed" before its annotations were recorded.
        w.write_frame_images(0, 3, &images(&frames[3])).unwrap();
        let e = err_text(w.write_frame_images(0, 2, &images(&frames[2])));
        assert!(e.contains("already recorded"), "{e}");
        let e = err_text(w.write_frame_images(5, 0, &images(&frames[2])));
        assert!(e.contains("begin_scene"), "{e}");
        let all: Vec<u32> = w.completed_frames(0).unwrap().into_iter().collect();
        assert_eq!(all, [0, 1, 2]);
        // Dropped on the floor, as a kill would.
    }
    // Frame 1 loses a mask, and a killed write left a temporary behind.
    std::fs::remove_file(scene.join("mask_visib/000001_000001.png")).unwrap();
    let tmp = scene.join("rgb/.000004.png.999-0.tmp");
    std::fs::write(&tmp, b"partial").unwrap();

    let mut w = SplitWriter::create(dir.path(), "train_pbr", camera(), png_options()).unwrap();
    let done: Vec<u32> = w.completed_frames(0).unwrap().into_iter().collect();
    assert_eq!(done, [0, 2], "missing image -> incomplete");
    let begun: Vec<u32> = w.begin_scene(0).unwrap().into_iter().collect();
    assert_eq!(begun, done);
    // Resuming drops the incomplete entry, cleans temporaries, and redoes the frames.
    for im in [1u32, 3] {
        let f = &frames[im as usize];
        w.write_frame(0, im, &images(f), f.ann.clone()).unwrap();
    }
    assert!(!tmp.exists(), "temporary removed on resume");
    w.finish().unwrap();
    let done: Vec<u32> = SplitWriter::create(dir.path(), "train_pbr", camera(), png_options())
        .unwrap()
        .completed_frames(0)
        .unwrap()
        .into_iter()
        .collect();
    assert_eq!(done, [0, 1, 2, 3]);
    let s = BopSplit::open(&dir.path().join("train_pbr"))
        .unwrap()
        .scene(0)
        .unwrap();
    assert_eq!(s.load_mask_visib(1, 1).unwrap(), frames[1].visib[1]);
}

#[test]
fn flush_every_defers_the_commit() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let opts = WriterOptions {
        flush_every: 2,
        ..png_options()
    };
    let mut w = SplitWriter::create(dir.path(), "train_pbr", camera(), opts).unwrap();
    let f = random_frame(&mut rng, 1);
    w.write_frame(0, 0, &images(&f), f.ann.clone()).unwrap();
    assert!(w.completed_frames(0).unwrap().is_empty(), "not flushed yet");
    w.write_frame(0, 1, &images(&f), f.ann.clone()).unwrap();
    assert_eq!(w.completed_frames(0).unwrap().len(), 2);
    w.write_frame(0, 2, &images(&f), f.ann.clone()).unwrap();
    w.finish_scene(0).unwrap();
    assert_eq!(w.completed_frames(0).unwrap().len(), 3);
}
