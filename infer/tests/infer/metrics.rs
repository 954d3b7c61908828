//! ADD, ADD-S and the two protocols: hand-computed cases, a brute-force cross-check of the
//! k-d tree, and the metrics-linemod fixture (bop_toolkit and YCB_Video_toolbox figures for
//! real LineMod models).

use std::collections::BTreeMap;
use std::path::PathBuf;

use pam_infer::metrics::{
    ModelPoints, ProtocolScores, add, adi, linemod_accuracy_pct, share_below_pct, vocap_auc_pct,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use scenes::catalogue::Dataset;
use scenes::glam::{DMat3, DVec3};
use scenes::mesh::{LoadOptions, Mesh};
use scenes::models_info::read_models_info;
use scenes::{Pose, Quaternion};

use crate::common;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// The 8 corners of the cube [-s, s]^3.
fn cube(s: f64) -> Vec<DVec3> {
    (0..8)
        .map(|i| {
            let c = |bit: i32| if i & bit != 0 { s } else { -s };
            DVec3::new(c(1), c(2), c(4))
        })
        .collect()
}

#[test]
fn translation_only_error_gives_add_equal_to_the_offset() {
    let pts = cube(0.5);
    let gt = Pose::new(DMat3::IDENTITY, DVec3::new(10.0, -20.0, 700.0));
    let est = Pose::new(DMat3::IDENTITY, gt.t_mm + DVec3::new(3.0, 4.0, 0.0));
    assert!(close(add(&est, &gt, &pts), 5.0, 1e-12));
    // ADD-S: each gt corner's nearest estimated corner, by hand. The estimate is the cube
    // moved by (3, 4, 0); a gt corner (x, y, z) is nearest to the moved corner (-0.5 + 3,
    // -0.5 + 4, z), at distance sqrt((2.5 - x)^2 + (3.5 - y)^2).
    let expected = (13f64.sqrt() + 5.0 + 20f64.sqrt() + 18f64.sqrt()) / 4.0;
    assert!(close(adi(&est, &gt, &pts), expected, 1e-12));
}

#[test]
fn adi_pairs_each_gt_point_with_its_nearest_estimated_point() {
    // Three points; the estimate is rotated by 90 degrees about z.
    let pts = vec![
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
        DVec3::new(0.0, 0.0, 3.0),
    ];
    let gt = Pose::IDENTITY;
    let est = Pose::from_quaternion(
        Quaternion::from_axis_angle(DVec3::Z, std::f64::consts::FRAC_PI_2),
        DVec3::ZERO,
    );
    // Estimated points: (0, 1, 0), (-2, 0, 0), (0, 0, 3).
    // ADD: |(1,0,0) - (0,1,0)| = sqrt 2, |(0,2,0) - (-2,0,0)| = 2 sqrt 2, 0.
    assert!(close(add(&est, &gt, &pts), 2f64.sqrt(), 1e-12));
    // ADD-S (gt -> nearest est): sqrt 2, 1, 0. The other direction would give
    // (1 + 2 sqrt 2 + 0) / 3, which this pins out.
    let expected = (2f64.sqrt() + 1.0) / 3.0;
    assert!(close(adi(&est, &gt, &pts), expected, 1e-12));
}

#[test]
fn rotation_by_a_symmetry_gives_zero_adi_but_positive_add() {
    // 12 points on a ring of radius 50 mm: a turn of 30 degrees about its axis maps it onto
    // itself.
    let pts: Vec<DVec3> = (0..12)
        .map(|i| {
            let a = i as f64 * std::f64::consts::PI / 6.0;
            DVec3::new(50.0 * a.cos(), 50.0 * a.sin(), 0.0)
        })
        .collect();
    let gt = Pose::new(
        Quaternion::from_axis_angle(DVec3::new(1.0, 2.0, 0.5), 0.8).to_matrix(),
        DVec3::new(30.0, 10.0, 900.0),
    );
    let turn = Pose::from_quaternion(
        Quaternion::from_axis_angle(DVec3::Z, std::f64::consts::PI / 6.0),
        DVec3::ZERO,
    );
    let est = gt.compose(&turn);
    assert!(adi(&est, &gt, &pts) < 1e-9);
    // Every point moves to its neighbour: a chord of 30 degrees.
    let chord = 2.0 * 50.0 * (std::f64::consts::PI / 12.0).sin();
    assert!(close(add(&est, &gt, &pts), chord, 1e-9));
}

#[test]
fn kd_tree_adi_matches_brute_force() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut random = |lo: f64, hi: f64| rng.random_range(lo..hi);
    for n in [1usize, 7, 300, 5000] {
        let pts: Vec<DVec3> = (0..n)
            .map(|_| {
                DVec3::new(
                    random(-60.0, 60.0),
                    random(-30.0, 30.0),
                    random(-10.0, 10.0),
                )
            })
            .collect();
        let model = ModelPoints::new(pts.clone());
        for _ in 0..3 {
            let pose = |r: &mut dyn FnMut(f64, f64) -> f64| {
                let q = Quaternion::new(r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0), r(-1.0, 1.0));
                Pose::from_quaternion(
                    q,
                    DVec3::new(r(-50.0, 50.0), r(-50.0, 50.0), r(500.0, 900.0)),
                )
            };
            let gt = pose(&mut random);
            let mut est = gt;
            est.t_mm += DVec3::new(random(-8.0, 8.0), random(-8.0, 8.0), random(-8.0, 8.0));
            est.r = Quaternion::from_axis_angle(DVec3::new(1.0, -1.0, 0.3), random(-0.3, 0.3))
                .to_matrix()
                * est.r;
            // bop_toolkit's procedure, by brute force: transform both, nearest by search.
            let est_pts: Vec<DVec3> = pts.iter().map(|p| est.transform_point(*p)).collect();
            let brute = pts
                .iter()
                .map(|p| {
                    let g = gt.transform_point(*p);
                    est_pts
                        .iter()
                        .map(|e| e.distance(g))
                        .fold(f64::INFINITY, f64::min)
                })
                .sum::<f64>()
                / n as f64;
            let got = model.adi(&est, &gt);
            assert!(
                close(got, brute, 1e-9 * brute.max(1.0)),
                "n={n}: {got} vs {brute}"
            );
            assert!(got <= model.add(&est, &gt) + 1e-9);
        }
    }
    assert!(adi(&Pose::IDENTITY, &Pose::IDENTITY, &[]).is_nan());
}

#[test]
fn vocap_matches_hand_computed_areas() {
    // [0, 10, missing], n = 3: the toolbox credits [0, 10] with 2/3 and [10, 100] with 2/3.
    let auc = vocap_auc_pct(&[Some(0.0), Some(10.0), None]);
    assert!(close(auc, 200.0 / 3.0, 1e-12), "{auc}");
    // 150 mm is beyond 0.1 m, so infinite; n = 4, finite sorted [5, 30]:
    // 5 x 1/4 + 25 x 2/4 + 70 x 2/4 = 48.75 (of 100).
    let auc = vocap_auc_pct(&[Some(30.0), Some(150.0), Some(5.0), None]);
    assert!(close(auc, 48.75, 1e-12), "{auc}");
    // Equal distances make a zero-width step: 10 x 1/2 + 0 + 90 x 1 = 95.
    assert!(close(vocap_auc_pct(&[Some(10.0), Some(10.0)]), 95.0, 1e-12));
    // Exactly 0.1 m is kept (the toolbox sets only d > 0.1 to infinity).
    assert!(close(vocap_auc_pct(&[Some(100.0), None]), 50.0, 1e-12));
    assert_eq!(vocap_auc_pct(&[None, Some(100.5), Some(f64::NAN)]), 0.0);
    assert!(vocap_auc_pct(&[]).is_nan());
}

#[test]
fn linemod_and_threshold_shares_are_strict_and_count_missing() {
    // Threshold 0.1 x 102.1 = 10.21: 5 and 10.2 pass, 10.21 does not, missing fails.
    let d = [Some(5.0), Some(10.2), None, Some(10.21)];
    assert!(close(linemod_accuracy_pct(&d, 102.1), 50.0, 1e-12));
    let d = [Some(19.9), Some(20.0), None];
    assert!(close(share_below_pct(&d, 20.0), 100.0 / 3.0, 1e-12));
    // ProtocolScores picks ADD-S for symmetric objects.
    let add = [Some(30.0), Some(1.0)];
    let adi = [Some(2.0), Some(1.0)];
    assert_eq!(
        ProtocolScores::of_object(&add, &adi, 100.0, false).lm_accuracy_pct,
        50.0
    );
    assert_eq!(
        ProtocolScores::of_object(&add, &adi, 100.0, true).lm_accuracy_pct,
        100.0
    );
}

/// One distance per case, in mm; `None` for a missing estimate.
type Distances = Vec<Option<f64>>;

fn f64s<const N: usize>(v: &serde_json::Value) -> [f64; N] {
    let a = v.as_array().expect("an array");
    assert_eq!(a.len(), N);
    std::array::from_fn(|i| a[i].as_f64().expect("a number"))
}

#[test]
fn fixture_metrics_linemod() {
    let fixture = match std::env::var_os("PAM_METRICS_FIXTURE") {
        Some(p) => PathBuf::from(p),
        None => match common::shared("fixtures/metrics-linemod/expected.json") {
            Some(p) => p,
            None => return,
        },
    };
    let Some(models_dir) = common::shared("meshes/lm/models_eval") else {
        return;
    };
    let text = std::fs::read_to_string(&fixture).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    let infos = read_models_info(&models_dir.join("models_info.json")).unwrap();

    let cases = doc["cases"].as_array().unwrap();
    assert!(!cases.is_empty());
    let mut ids: Vec<u32> = cases
        .iter()
        .map(|c| c["obj_id"].as_u64().unwrap() as u32)
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let models: BTreeMap<u32, ModelPoints> = ids
        .iter()
        .map(|&id| {
            let path = models_dir.join(format!("obj_{id:06}.ply"));
            let mesh = Mesh::load(&path, &LoadOptions::default()).unwrap();
            (id, ModelPoints::from_mesh(&mesh))
        })
        .collect();
    // (ADD, ADD-S) per case, None for a missing estimate; in parallel, since an unoptimised
    // test build takes a while over the ~10 000 vertices.
    let computed: Vec<Option<(f64, f64)>> = cases
        .par_iter()
        .map(|case| {
            if case["R_est"].is_null() {
                return None;
            }
            let model = &models[&(case["obj_id"].as_u64().unwrap() as u32)];
            let gt = Pose::from_row_major(f64s(&case["R_gt"]), f64s(&case["t_gt"]));
            let est = Pose::from_row_major(f64s(&case["R_est"]), f64s(&case["t_est"]));
            Some((model.add(&est, &gt), model.adi(&est, &gt)))
        })
        .collect();
    // Per object: (ADD, ADD-S) per case.
    let mut distances: BTreeMap<u32, (Distances, Distances)> = BTreeMap::new();
    for (i, (case, got)) in cases.iter().zip(computed).enumerate() {
        let obj_id = case["obj_id"].as_u64().unwrap() as u32;
        let (adds, adis) = distances.entry(obj_id).or_default();
        match got {
            None => assert!(case["add"].is_null() && case["adi"].is_null(), "case {i}"),
            Some((a, s)) => {
                let (ea, es) = (case["add"].as_f64().unwrap(), case["adi"].as_f64().unwrap());
                assert!(
                    close(a, ea, 1e-6),
                    "case {i} (object {obj_id}): add {a} vs {ea}"
                );
                assert!(
                    close(s, es, 1e-6),
                    "case {i} (object {obj_id}): adi {s} vs {es}"
                );
            }
        }
        adds.push(got.map(|g| g.0));
        adis.push(got.map(|g| g.1));
    }

    let per_object = doc["per_object"].as_object().unwrap();
    assert_eq!(per_object.len(), distances.len());
    for (key, expected) in per_object {
        let obj_id: u32 = key.parse().unwrap();
        let symmetric = expected["symmetric"].as_bool().unwrap();
        assert_eq!(
            symmetric,
            Dataset::LineMod.densefusion_symmetric().contains(&obj_id),
            "object {obj_id}: the fixture's symmetry is DenseFusion's"
        );
        let diameter = infos[&obj_id].diameter_mm;
        assert!(close(
            diameter,
            expected["diameter"].as_f64().unwrap(),
            1e-9
        ));
        let (adds, adis) = &distances[&obj_id];
        let got = ProtocolScores::of_object(adds, adis, diameter, symmetric);
        for (name, value) in [
            ("lm_accuracy_pct", got.lm_accuracy_pct),
            ("auc_adi_pct", got.auc_adi_pct),
            ("auc_add_pct", got.auc_add_pct),
            ("adi_below_20mm_pct", got.adi_below_20mm_pct),
        ] {
            let want = expected[name].as_f64().unwrap();
            assert!(
                close(value, want, 1e-6),
                "object {obj_id} {name}: {value} vs {want}"
            );
        }
    }
}
