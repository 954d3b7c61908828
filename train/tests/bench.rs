//! `pam-train bench`: a tiny run gives finite, consistent figures for both variants, and the
//! synthetic samples are what the bench says they are.

use pam_infer::bench::NetSize;
use pam_train::bench::{
    PamVariant, TrainBenchConfig, bench_training_config, run_train_bench, synthetic_sample,
};

fn tiny() -> TrainBenchConfig {
    TrainBenchConfig {
        sizes: vec![NetSize::Cpu],
        points: vec![50],
        repeats: 2,
        warmup: 0,
        // A step every second sample: the run stops after the first timed step.
        accumulation: 2,
        split: true,
        ..TrainBenchConfig::default()
    }
}

fn finite_positive(x: f64, what: &str) {
    assert!(x.is_finite() && x > 0.0, "{what} = {x}");
}

#[test]
fn tiny_run_reports_finite_positive_figures_for_base_and_pam() {
    let report = run_train_bench(&tiny()).expect("bench runs");
    assert_eq!(report.rows.len(), 2);
    assert_eq!(
        report.rows.iter().map(|r| r.pam).collect::<Vec<_>>(),
        [PamVariant::Base, PamVariant::Pam]
    );
    assert!(report.threads >= 1);
    for r in &report.rows {
        finite_positive(r.ms_per_sample, "ms_per_sample");
        finite_positive(r.samples_per_second, "samples_per_second");
        assert!((r.samples_per_second * r.ms_per_sample - 1000.0).abs() < 1e-6);
        assert!(r.sample_ms_min <= r.sample_ms && r.sample_ms <= r.sample_ms_max);
        assert!(r.adam_step_ms >= 0.0 && r.adam_step_ms.is_finite());
        // The step is amortised over the 2 samples of a cycle.
        assert!((r.ms_per_sample - (r.sample_ms + r.adam_step_ms / 2.0)).abs() < 1e-9);
        // 2 samples without a step and at least the one with it.
        assert!(r.timed_samples >= 3, "{} samples timed", r.timed_samples);
        assert_eq!(r.crop, [120, 160]);
        assert_eq!(r.network_hw, [48, 64], "0.4 x 120x160");
        assert_eq!(r.points, 50);
        let split = r.split.expect("split asked for");
        for (x, what) in [
            (split.forward_ms, "forward"),
            (split.loss_ms, "loss"),
            (split.backward_ms, "backward"),
            (split.adam_step_ms, "adam step"),
        ] {
            finite_positive(x, what);
        }
        let sum = split.forward_ms + split.loss_ms + split.backward_ms + split.adam_step_ms / 2.0;
        assert!((split.total_ms - sum).abs() < 1e-9);
    }
    let (base, pam) = (&report.rows[0], &report.rows[1]);
    assert!(
        pam.params > base.params,
        "PAM {} params, base {}",
        pam.params,
        base.params
    );
    let ratio = report
        .pam_ratio(NetSize::Cpu, 50)
        .expect("both variants ran");
    assert!((ratio - pam.ms_per_sample / base.ms_per_sample).abs() < 1e-12);
    assert_eq!(report.pam_ratio(NetSize::Full, 50), None);
    assert_eq!(report.ms_per_sample, base.ms_per_sample);

    let json: serde_json::Value = serde_json::to_value(&report).unwrap();
    let row = &json["rows"][1];
    assert_eq!(row["config"], "cpu");
    assert_eq!(row["pam"], "pam");
    assert_eq!(row["points"], 50);
    assert_eq!(row["crop"], serde_json::json!([120, 160]));
    for key in ["ms_per_sample", "samples_per_second", "threads", "backend"] {
        assert!(!row[key].is_null(), "row has no {key}");
    }
    let table = report.to_table();
    assert!(table.contains("| Cpu | 50 | "), "{table}");
    assert!(table.contains("PAM / base"), "{table}");
}

#[test]
fn base_rows_have_no_attention_and_pam_rows_do() {
    let config = TrainBenchConfig::default();
    for size in [NetSize::Full, NetSize::Cpu] {
        let base = bench_training_config(size, PamVariant::Base, 500, &config);
        let pam = bench_training_config(size, PamVariant::Pam, 500, &config);
        assert!(base.estimator.active_sites().is_empty());
        assert!(base.refiner.pam == base.estimator.pam);
        assert!(!pam.estimator.active_sites().is_empty());
        assert_eq!(pam.estimator.pam.reduction, 16);
        assert_eq!(base.accumulation, 8);
        base.validate().expect("base config valid");
        pam.validate().expect("pam config valid");
    }
}

#[test]
fn batched_rows_time_whole_batches_and_step_every_other_batch() {
    let config = TrainBenchConfig {
        batch_size: 3,
        split: false,
        variants: vec![PamVariant::Base],
        ..tiny()
    };
    // The smallest multiple of 3 that is at least 2 and two batches.
    assert_eq!(pam_train::bench::bench_accumulation(&config), 6);
    let report = run_train_bench(&config).expect("bench runs");
    let r = &report.rows[0];
    assert_eq!((r.batch_size, r.accumulation), (3, 6));
    assert!((r.ms_per_sample - (r.sample_ms + r.adam_step_ms / 6.0)).abs() < 1e-9);
    // Two plain batches and one with the step, three samples each.
    assert!(
        r.timed_samples >= 9 && r.timed_samples.is_multiple_of(3),
        "{}",
        r.timed_samples
    );
    assert!(report.to_table().contains("batches of 3"));
    let split = run_train_bench(&TrainBenchConfig {
        split: true,
        ..config
    });
    assert!(split.unwrap_err().to_string().contains("--split"));
}

#[test]
fn zero_repeats_is_refused() {
    let config = TrainBenchConfig {
        repeats: 0,
        ..tiny()
    };
    let err = run_train_bench(&config).unwrap_err().to_string();
    assert!(err.contains("repeats"), "{err}");
}

fn dist(a: [f32; 3], b: [f32; 3]) -> f64 {
    (0..3)
        .map(|k| (a[k] as f64 - b[k] as f64).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn synthetic_sample_is_a_rigid_image_of_the_model_with_valid_indices() {
    let net = pam_infer::model::PoseNetConfig::cpu(50, 13);
    let s = synthetic_sample(&net, [120, 160], 30, 7);
    assert_eq!(s.num_points(), 50);
    assert_eq!(s.num_model_points(), 30);
    assert_eq!(s.image_hw, [48, 64]);
    assert_eq!(s.image.len(), 3 * 48 * 64);
    assert!(s.image.iter().all(|v| v.is_finite()));
    assert!(!s.symmetric);

    // A rotation plus (0, 0, 0.8 m): distances between points and to the origin are kept.
    let t = [0.0, 0.0, 0.8];
    for i in 0..30 {
        let (m, y) = (s.model_points_m[i], s.target_m[i]);
        assert!((dist(y, t) - dist(m, [0.0; 3])).abs() < 1e-6, "point {i}");
        for j in 0..i {
            let dm = dist(m, s.model_points_m[j]);
            let dy = dist(y, s.target_m[j]);
            assert!((dm - dy).abs() < 1e-6, "points {i}, {j}: {dm} vs {dy}");
        }
        assert!(m.iter().all(|c| c.abs() <= 0.05));
    }
    // Not the identity: some model point is not just shifted by t.
    assert!((0..30).any(|i| {
        let y = s.target_m[i];
        dist(s.model_points_m[i], [y[0], y[1], y[2] - 0.8]) > 1e-3
    }));

    let mut seen = s.choose.clone();
    seen.dedup();
    assert_eq!(seen.len(), 50, "choose is sorted and distinct");
    for (i, (&c, &nc)) in s.choose.iter().zip(&s.network_choose).enumerate() {
        assert!(c < 120 * 160);
        // Pixel (row, col) of the 160-wide crop lands in (floor(0.4 row), floor(0.4 col)) of
        // the 64-wide network input.
        let (r, col) = (c / 160, c % 160);
        assert_eq!(nc, (r * 2 / 5) * 64 + col * 2 / 5, "point {i}");
        let p = s.points_m[i];
        assert!((0.75..0.85).contains(&p[2]) && p[0].abs() <= 0.05 && p[1].abs() <= 0.05);
    }
    assert_eq!(s, synthetic_sample(&net, [120, 160], 30, 7), "seeded");
    assert_ne!(
        s.points_m,
        synthetic_sample(&net, [120, 160], 30, 8).points_m
    );
}
