//! The benchmark runs (a smoke test: tiny batches, nothing timed against a bound).

use burn::prelude::*;
use pam_train::classify::{ClassifyBenchConfig, run_classify_bench};

use crate::common::lock_device_rng;

#[test]
fn the_bench_times_four_networks() {
    let _turn = lock_device_rng();
    let report = run_classify_bench(&ClassifyBenchConfig {
        batch: 2,
        points: 64,
        classes: 5,
        repeats: 1,
        warmup: 0,
        dgcnn_k: Some(4),
        device: Some(Device::flex()),
        ..ClassifyBenchConfig::default()
    })
    .unwrap();
    let names: Vec<&str> = report.rows.iter().map(|r| r.network.as_str()).collect();
    assert_eq!(names, ["PointNet", "PointNet+PAM", "DGCNN", "DGCNN+PAM"]);
    for r in &report.rows {
        assert!(r.forward_ms > 0.0 && r.train_ms > 0.0, "{r:?}");
    }
    // PAMs add parameters: PointNet's three sites, DGCNN's four.
    assert!(report.rows[1].params > report.rows[0].params);
    assert!(report.rows[3].params > report.rows[2].params);
    assert!(report.to_table().contains("DGCNN+PAM"));
    assert!(serde_json::to_string(&report).unwrap().contains("train_ms"));
}
