//! Small YCB-Video and LineMod files written by the tests: the `.mat` quirks the reader must
//! absorb (one object, so 3x4 poses; float32; whole doubles stored as uint8), and broken
//! files, whose errors must name the file and the field.

use std::path::Path;

use glam::{DMat3, DVec3};
use image::{GrayImage, ImageBuffer, Luma, Rgb, RgbImage};
use scenes::real::{LinemodPreprocessed, YcbVideo};

use super::mat_writer::{Class, Var, mat_bytes};

const W: u32 = 8;
const H: u32 = 6;
const K: [f64; 9] = [10.0, 0.0, 0.0, 0.0, 11.0, 0.0, 3.5, 2.5, 1.0]; // column-major
/// One pose, [R | t] column-major: R is 90 degrees about z (x -> y), t in metres.
const POSE: [f64; 12] = [
    0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.01, -0.02, 0.5,
];

/// A dataset root with frame `data_syn/000000`: images of W x H, class 21 on the left half.
fn write_frame(root: &Path, vars: &[Var]) {
    let dir = root.join("data_syn");
    std::fs::create_dir_all(&dir).unwrap();
    RgbImage::from_pixel(W, H, Rgb([10, 20, 30]))
        .save(dir.join("000000-color.png"))
        .unwrap();
    ImageBuffer::<Luma<u16>, Vec<u16>>::from_fn(W, H, |x, _| Luma([5000 + x as u16]))
        .save(dir.join("000000-depth.png"))
        .unwrap();
    GrayImage::from_fn(W, H, |x, _| Luma([if x < W / 2 { 21 } else { 0 }]))
        .save(dir.join("000000-label.png"))
        .unwrap();
    std::fs::write(dir.join("000000-meta.mat"), mat_bytes(vars)).unwrap();
}

fn vars<'a>(cls: &'a [f64], poses: &'a [f64], pose_dims: &'a [i32]) -> Vec<Var<'a>> {
    vec![
        Var {
            name: "cls_indexes",
            dims: &[1, 1],
            values: cls,
            class: Class::DoubleAsUint8,
        },
        Var {
            name: "poses",
            dims: pose_dims,
            values: poses,
            class: Class::Single,
        },
        Var {
            name: "intrinsic_matrix",
            dims: &[3, 3],
            values: &K,
            class: Class::Double,
        },
        Var {
            name: "factor_depth",
            dims: &[1, 1],
            values: &[10000.0],
            class: Class::Double,
        },
    ]
}

#[test]
fn a_single_object_frame_with_3x4_float32_poses_reads() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), &vars(&[21.0], &POSE, &[3, 4]));
    let ds = YcbVideo::open(dir.path()).unwrap();
    // No classes.txt: the 21 YCB-Video names.
    assert_eq!(ds.class_name(21), Some("061_foam_brick"));
    let f = ds.frame("data_syn/000000").unwrap();
    assert_eq!((f.intrinsics.fx, f.intrinsics.fy), (10.0, 11.0));
    assert_eq!((f.intrinsics.cx, f.intrinsics.cy), (3.5, 2.5));
    assert_eq!(f.objects.len(), 1);
    let o = &f.objects[0];
    assert_eq!(o.obj_id, 21);
    let r = DMat3::from_cols(DVec3::Y, -DVec3::X, DVec3::Z);
    let diff = (o.pose.r - r).to_cols_array();
    assert!(diff.iter().all(|d| d.abs() < 1e-7), "{:?}", o.pose.r);
    // float32 metres to mm: 0.01 m is 10 mm within float32 rounding.
    assert!((o.pose.t_mm - DVec3::new(10.0, -20.0, 500.0)).length() < 1e-4);
    assert_eq!(o.mask_visib.get_pixel(0, 0).0[0], 255);
    assert_eq!(o.mask_visib.get_pixel(W - 1, 0).0[0], 0);
    // 5003 units of 0.1 mm.
    assert_eq!(f.depth_mm.get_pixel(3, 1).0[0], 500.3);
}

#[test]
fn missing_or_misshapen_meta_fields_are_errors_naming_file_and_field() {
    let poses2 = [POSE, POSE].concat();
    let cases: [(&str, Vec<Var>); 3] = [
        (
            "poses",
            vars(&[21.0], &POSE, &[3, 4])
                .into_iter()
                .filter(|v| v.name != "poses")
                .collect(),
        ),
        (
            "factor_depth",
            vars(&[21.0], &POSE, &[3, 4])
                .into_iter()
                .filter(|v| v.name != "factor_depth")
                .collect(),
        ),
        // Two poses for one class.
        ("poses", vars(&[21.0], &poses2, &[3, 4, 2])),
    ];
    for (field, v) in cases {
        let dir = tempfile::tempdir().unwrap();
        write_frame(dir.path(), &v);
        let err = YcbVideo::open(dir.path())
            .unwrap()
            .frame("data_syn/000000")
            .unwrap_err()
            .to_string();
        assert!(err.contains("000000-meta.mat"), "{err}");
        assert!(err.contains(&format!("\"{field}\"")), "{err}");
    }
    // A class id past the class list.
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), &vars(&[22.0], &POSE, &[3, 4]));
    let err = YcbVideo::open(dir.path())
        .unwrap()
        .frame("data_syn/000000")
        .unwrap_err()
        .to_string();
    assert!(err.contains("cls_indexes") && err.contains("22"), "{err}");
    // Not a MATLAB file at all.
    std::fs::write(dir.path().join("data_syn/000000-meta.mat"), b"hello").unwrap();
    let err = YcbVideo::open(dir.path())
        .unwrap()
        .meta("data_syn/000000")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("000000-meta.mat") && err.contains("MATLAB"),
        "{err}"
    );
}

#[test]
fn ids_outside_the_root_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ds = YcbVideo::open(dir.path()).unwrap();
    for id in ["../data/0000/000001", "/etc/x", ""] {
        assert!(ds.frame(id).is_err(), "{id}");
    }
}

#[test]
fn broken_points_xyz_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let m = dir.path().join("models/025_mug");
    std::fs::create_dir_all(&m).unwrap();
    std::fs::write(m.join("points.xyz"), "0.1 0.2 0.3\n0.1 0.2\n").unwrap();
    let err = YcbVideo::open(dir.path())
        .unwrap()
        .points_xyz("025_mug")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("points.xyz") && err.contains("line 2"),
        "{err}"
    );
}

fn linemod_error(gt_yml: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("data/01");
    std::fs::create_dir_all(&obj).unwrap();
    std::fs::write(obj.join("gt.yml"), gt_yml).unwrap();
    LinemodPreprocessed::open(dir.path())
        .unwrap()
        .object(1)
        .unwrap_err()
        .to_string()
}

#[test]
fn missing_or_broken_gt_yml_fields_are_errors_naming_file_and_field() {
    let r = "cam_R_m2c: [1, 0, 0, 0, 1, 0, 0, 0, 1]";
    let t = "cam_t_m2c: [1, 2, 900]";
    let bb = "obj_bb: [1, 2, 3, 4]";
    let id = "obj_id: 1";
    let cases = [
        (format!("0:\n- {r}\n  {bb}\n  {id}\n"), "cam_t_m2c"),
        (format!("0:\n- {t}\n  {bb}\n  {id}\n"), "cam_R_m2c"),
        (format!("0:\n- {r}\n  {t}\n  {id}\n"), "obj_bb"),
        (format!("0:\n- {r}\n  {t}\n  {bb}\n"), "obj_id"),
        // Eight rotation entries.
        (
            format!("0:\n- cam_R_m2c: [1, 0, 0, 0, 1, 0, 0, 0]\n  {t}\n  {bb}\n  {id}\n"),
            "cam_R_m2c",
        ),
    ];
    for (text, field) in cases {
        let err = linemod_error(&text);
        assert!(err.contains("gt.yml"), "{err}");
        assert!(err.contains(&format!("\"{field}\"")), "{field}: {err}");
        assert!(err.contains("frame 0"), "{err}");
    }
    // A YAML syntax error: the position in the file.
    let err = linemod_error(&format!("0:\n- {r}\n  cam_t_m2c: [1, 2\n"));
    assert!(err.contains("gt.yml") && err.contains("line"), "{err}");
    // A wrong type: the field is named by the YAML library.
    let err = linemod_error(&format!("0:\n- {r}\n  {t}\n  {bb}\n  obj_id: ape\n"));
    assert!(err.contains("gt.yml"), "{err}");
    println!("{err}");
}

#[test]
fn missing_gt_yml_and_info_fields_name_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("data/01");
    std::fs::create_dir_all(&obj).unwrap();
    let ds = LinemodPreprocessed::open(dir.path()).unwrap();
    let err = ds.object(1).unwrap_err().to_string();
    assert!(err.contains("gt.yml"), "{err}");
    std::fs::write(
        obj.join("gt.yml"),
        "0:\n- {cam_R_m2c: [1, 0, 0, 0, 1, 0, 0, 0, 1], cam_t_m2c: [1, 2, 900], obj_bb: [1, 2, 3, 4], obj_id: 1}\n",
    )
    .unwrap();
    std::fs::write(obj.join("info.yml"), "0: {depth_scale: 1.0}\n").unwrap();
    let err = ds.object(1).unwrap_err().to_string();
    assert!(
        err.contains("info.yml") && err.contains("\"cam_K\""),
        "{err}"
    );
    assert!(LinemodPreprocessed::open(&dir.path().join("nothing")).is_err());
}

#[test]
fn image_sets_list_frame_ids_and_refuse_ids_leaving_the_root() {
    let dir = tempfile::tempdir().unwrap();
    write_frame(dir.path(), &vars(&[21.0], &POSE, &[3, 4]));
    let sets = dir.path().join("image_sets");
    std::fs::create_dir_all(&sets).unwrap();
    std::fs::write(sets.join("keyframe.txt"), "data_syn/000000\n\n").unwrap();
    std::fs::write(sets.join("bad.txt"), "data_syn/000000\n../../etc/passwd\n").unwrap();
    let ds = YcbVideo::open(dir.path()).unwrap();
    let ids = ds.list("keyframe").unwrap();
    assert_eq!(ids, vec!["data_syn/000000".to_string()]);
    assert_eq!(ds.list("keyframe.txt").unwrap(), ids);
    assert_eq!(ds.frame(&ids[0]).unwrap().objects.len(), 1);
    let err = ds.list("bad").unwrap_err().to_string();
    assert!(err.contains("bad.txt") && err.contains("line 2"), "{err}");
    let err = ds.list("missing").unwrap_err().to_string();
    assert!(err.contains("missing.txt"), "{err}");
}
