//! The BOP results CSV: bit-exact round trips, the layout bop_toolkit reads, and errors that
//! name the line and column of bad input.

use std::path::{Path, PathBuf};

use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::bop::results::{PoseEstimate, RESULTS_HEADER, read_results, write_results};
use scenes::{Pose, Quaternion};

fn estimate(scene_id: u32, im_id: u32, obj_id: u32, time_s: f64) -> PoseEstimate {
    PoseEstimate {
        scene_id,
        im_id,
        obj_id,
        score: 0.5,
        pose: Pose::IDENTITY,
        time_s,
    }
}

fn write_text(dir: &Path, text: &str) -> PathBuf {
    let path = dir.join("results.csv");
    std::fs::write(&path, text).unwrap();
    path
}

/// The error message of reading `text`, which must fail.
fn read_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(dir.path(), text);
    let err = read_results(&path)
        .expect_err("the file is invalid")
        .to_string();
    assert!(err.contains("results.csv"), "no file name in: {err}");
    err
}

const IDENTITY_R: &str = "1 0 0 0 1 0 0 0 1";

#[test]
fn round_trip_is_bit_exact() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut estimates = Vec::new();
    for i in 0..200u32 {
        let q = Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let t = DVec3::new(
            rng.random_range(-300.0..300.0),
            rng.random_range(-300.0..300.0),
            rng.random_range(300.0..2000.0),
        );
        estimates.push(PoseEstimate {
            scene_id: i / 20,
            im_id: i / 4,
            obj_id: 1 + i % 21,
            score: rng.random_range(0.0..1.0),
            pose: Pose::from_quaternion(q, t),
            time_s: (i / 4) as f64 * 0.1 + 1.0 / 3.0,
        });
    }
    // Values whose shortest form is awkward: tiny, huge, negative zero, 0.1 + 0.2.
    let mut odd = estimate(99, 0, 5, -1.0);
    odd.score = 0.1 + 0.2;
    odd.pose.t_mm = DVec3::new(-0.0, 1e-300, 1.7976931348623157e308);
    odd.pose.r.x_axis.y = 5e-324;
    odd.pose.r.z_axis.x = -1.2345678901234567e-17;
    estimates.push(odd);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sub/out.csv");
    write_results(&path, &estimates).unwrap();
    let back = read_results(&path).unwrap();
    assert_eq!(back.len(), estimates.len());
    for (a, b) in estimates.iter().zip(&back) {
        assert_eq!(
            (a.scene_id, a.im_id, a.obj_id),
            (b.scene_id, b.im_id, b.obj_id)
        );
        let bits = |e: &PoseEstimate| {
            let mut v = vec![e.score.to_bits(), e.time_s.to_bits()];
            v.extend(e.pose.r_row_major().map(f64::to_bits));
            v.extend(e.pose.t_mm.to_array().map(f64::to_bits));
            v
        };
        assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
    }
    // Atomic write: nothing but the file itself is left in the folder.
    assert_eq!(
        std::fs::read_dir(path.parent().unwrap()).unwrap().count(),
        1
    );
}

#[test]
fn layout_is_what_bop_toolkit_reads() {
    // 90 degrees about z, R = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]: written row by row, the
    // second value is R[0][1] = -1.
    let mut e = estimate(48, 1, 2, 0.25);
    let r = glam::DMat3::from_cols(
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(-1.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
    );
    e.pose = Pose::new(r, DVec3::new(-12.5, 30.0, 810.25));
    e.score = 0.95;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.csv");
    write_results(&path, &[e]).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        text,
        "scene_id,im_id,obj_id,score,R,t,time\n\
         48,1,2,0.95,0.0 -1.0 0.0 1.0 0.0 0.0 0.0 0.0 1.0,-12.5 30.0 810.25,0.25\n"
    );
    assert_eq!(RESULTS_HEADER, "scene_id,im_id,obj_id,score,R,t,time");
}

#[test]
fn reads_hand_written_files_with_crlf_blank_lines_and_integers() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_text(
        dir.path(),
        "scene_id,im_id,obj_id,score,R,t,time\r\n\
         2,7,11,1,0 -1 0 1 0 0 0 0 1,1 2 3,-1\r\n\
         \r\n\
         2,7,5, 0.5 , 1 0 0 0 1 0 0 0 1 , 4 5 6 ,-1\r\n",
    );
    let got = read_results(&path).unwrap();
    assert_eq!(got.len(), 2);
    assert_eq!((got[0].scene_id, got[0].im_id, got[0].obj_id), (2, 7, 11));
    assert_eq!(got[0].score, 1.0);
    assert_eq!(got[0].time_s, -1.0);
    // Row-major: the model's x axis maps to the camera's y axis.
    assert_eq!(got[0].pose.transform_vector(DVec3::X), DVec3::Y);
    assert_eq!(got[0].pose.t_mm, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(got[1].score, 0.5);
    assert_eq!(got[1].pose.t_mm, DVec3::new(4.0, 5.0, 6.0));
    // A header alone is an empty result set.
    let path = write_text(dir.path(), "scene_id,im_id,obj_id,score,R,t,time\n");
    assert!(read_results(&path).unwrap().is_empty());
}

#[test]
fn the_header_is_required() {
    let err = read_error(&format!("1,2,3,0.5,{IDENTITY_R},0 0 500,-1\n"));
    assert!(
        err.contains("line 1")
            && err.contains("expected the header")
            && err.contains(RESULTS_HEADER),
        "{err}"
    );
    let err = read_error("");
    assert!(err.contains("empty file"), "{err}");
    let err = read_error("scene_id,im_id,obj_id,score,R,t\n");
    assert!(
        err.contains("line 1") && err.contains("expected the header"),
        "{err}"
    );
}

#[test]
fn wrong_column_counts_name_the_line() {
    let head = format!("{RESULTS_HEADER}\n1,2,3,0.5,{IDENTITY_R},0 0 500,-1\n");
    let err = read_error(&format!("{head}1,2,3,0.5,{IDENTITY_R},0 0 500\n"));
    assert!(
        err.contains("line 3") && err.contains("6 comma-separated columns; expected 7"),
        "{err}"
    );
    let err = read_error(&format!("{head}1,2,3,0.5,{IDENTITY_R},0 0 500,-1,extra\n"));
    assert!(
        err.contains("line 3") && err.contains("8 comma-separated columns; expected 7"),
        "{err}"
    );
}

#[test]
fn bad_fields_name_the_line_column_and_expectation() {
    let ok = ["1", "2", "3", "0.5", IDENTITY_R, "0 0 500", "-1"];
    let cases: [(usize, &str, &str); 9] = [
        (
            0,
            "x",
            "column 1 (scene_id): expected a non-negative integer id, found `x`",
        ),
        (
            1,
            "-4",
            "column 2 (im_id): expected a non-negative integer id, found `-4`",
        ),
        (
            2,
            "1.5",
            "column 3 (obj_id): expected a non-negative integer id",
        ),
        (
            3,
            "high",
            "column 4 (score): expected a finite number, found `high`",
        ),
        (3, "NaN", "column 4 (score): expected a finite number"),
        (
            4,
            "1 0 0 0 1 0 0 0",
            "column 5 (R): expected 9 space-separated finite numbers, not 8",
        ),
        (
            4,
            "1 0 0 0 1 0 0 0 one",
            "column 5 (R): expected 9 space-separated finite numbers (`one`",
        ),
        (
            5,
            "0 0 500 1",
            "column 6 (t): expected 3 space-separated finite numbers, not 4",
        ),
        (
            6,
            "inf",
            "column 7 (time): expected a finite number, found `inf`",
        ),
    ];
    for (col, bad, expected) in cases {
        let mut fields = ok;
        fields[col] = bad;
        let text = format!("{RESULTS_HEADER}\n{}\n{}\n", ok.join(","), fields.join(","));
        let err = read_error(&text);
        assert!(err.contains(&format!("line 3, {expected}")), "{bad}: {err}");
    }
}

#[test]
fn one_time_per_image_is_enforced_on_both_sides() {
    let text = format!(
        "{RESULTS_HEADER}\n\
         1,2,3,0.5,{IDENTITY_R},0 0 500,0.1\n\
         1,3,3,0.5,{IDENTITY_R},0 0 500,0.7\n\
         1,2,4,0.5,{IDENTITY_R},0 0 500,0.2\n"
    );
    let err = read_error(&text);
    assert!(
        err.contains("line 4, column 7 (time)") && err.contains("line 2 has 0.1"),
        "{err}"
    );
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.csv");
    let err = write_results(&path, &[estimate(1, 2, 3, 0.1), estimate(1, 2, 4, 0.2)])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("estimate 1") && err.contains("estimate 0"),
        "{err}"
    );
    assert!(!path.exists(), "nothing is written on error");
}

#[test]
fn non_finite_values_are_not_written() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("w.csv");
    let mut e = estimate(1, 2, 3, -1.0);
    e.pose.t_mm.z = f64::NAN;
    let err = write_results(&path, &[e]).unwrap_err().to_string();
    assert!(
        err.contains(": t is NaN; expected a finite number"),
        "{err}"
    );
    let mut e = estimate(1, 2, 3, -1.0);
    e.score = f64::INFINITY;
    let err = write_results(&path, &[e]).unwrap_err().to_string();
    assert!(err.contains(": score is inf"), "{err}");
    assert!(!path.exists());
}
