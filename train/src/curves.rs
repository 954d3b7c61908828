//! What a run's curves and report show, from its `metrics.jsonl`: which task wrote the lines
//! (pose, segmentation or classification, told apart by their fields), the panels each task
//! plots, the events marked on them (a learning-rate or loss-weight change, the switch to the
//! refiner) and the columns of its epoch table. [`crate::learner::fit`] rewrites
//! `RUN/curves.svg` after every epoch; `pam-train report` writes the whole page.

use std::path::{Path, PathBuf};

use pam_report::plot::{LineChart, Marker, Plot, Series};
use pam_report::run::{CURVES_FILE, RunPage, curves_svg, write_run_report};
use serde_json::Value;

use crate::error::{Result, TrainError};
use crate::run_dir::{CONFIG_FILE, METRICS_FILE};

/// The task that wrote a run's metrics lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunKind {
    Pose,
    Seg,
    Classify,
}

impl RunKind {
    /// The task of a metrics line, by the fields only it writes.
    pub fn of_line(line: &Value) -> Option<RunKind> {
        if line.get("phase").is_some() && line.get("val_pass_rate").is_some() {
            Some(RunKind::Pose)
        } else if line.get("val_ce").is_some() {
            Some(RunKind::Seg)
        } else if line.get("test_overall_accuracy").is_some() {
            Some(RunKind::Classify)
        } else {
            None
        }
    }

    fn name(self) -> &'static str {
        match self {
            RunKind::Pose => "pose estimation",
            RunKind::Seg => "segmentation",
            RunKind::Classify => "point-cloud classification",
        }
    }
}

/// One curve: its label, the field and the factor its values are shown with.
type Curve = (&'static str, &'static str, f64);
/// One panel: its title, its y label and its curves.
type Panel = (&'static str, &'static str, &'static [Curve]);

fn panels(kind: RunKind) -> &'static [Panel] {
    match kind {
        RunKind::Pose => &[
            ("training loss", "loss", &[("train", "train_loss", 1.0)]),
            (
                "mean distance (ADD, ADD-S for symmetric objects)",
                "mm",
                &[
                    ("train", "train_distance_m", 1000.0),
                    ("validation", "val_distance_m", 1000.0),
                ],
            ),
            (
                "validation samples under 0.1 d",
                "%",
                &[("validation", "val_pass_rate", 100.0)],
            ),
        ],
        RunKind::Seg => &[
            (
                "cross-entropy per pixel",
                "nats",
                &[("train", "train_ce", 1.0), ("validation", "val_ce", 1.0)],
            ),
            (
                "pixel accuracy",
                "%",
                &[
                    ("train", "train_pixel_accuracy", 100.0),
                    ("validation", "val_pixel_accuracy", 100.0),
                ],
            ),
            (
                "validation mean IoU",
                "%",
                &[
                    ("objects", "val_mean_object_iou", 100.0),
                    ("with background", "val_mean_iou", 100.0),
                ],
            ),
        ],
        RunKind::Classify => &[
            (
                "loss",
                "nats",
                &[("train", "train_loss", 1.0), ("test", "test_ce", 1.0)],
            ),
            (
                "accuracy",
                "%",
                &[
                    ("train", "train_accuracy", 100.0),
                    ("test, overall", "test_overall_accuracy", 100.0),
                    ("test, class mean", "test_class_mean_accuracy", 100.0),
                ],
            ),
        ],
    }
}

/// The epoch table's columns: header, field, factor, decimals.
fn columns(kind: RunKind) -> &'static [(&'static str, &'static str, f64, usize)] {
    match kind {
        RunKind::Pose => &[
            ("train loss", "train_loss", 1.0, 4),
            ("train dist (mm)", "train_distance_m", 1000.0, 1),
            ("val dist (mm)", "val_distance_m", 1000.0, 1),
            ("val < 0.1 d (%)", "val_pass_rate", 100.0, 1),
            ("learning rate", "learning_rate", 1.0, 6),
            ("samples/s", "samples_per_second", 1.0, 2),
        ],
        RunKind::Seg => &[
            ("train CE", "train_ce", 1.0, 4),
            ("val CE", "val_ce", 1.0, 4),
            ("val pixel acc (%)", "val_pixel_accuracy", 100.0, 1),
            ("val object mIoU (%)", "val_mean_object_iou", 100.0, 1),
            ("learning rate", "learning_rate", 1.0, 6),
            ("images/s", "images_per_s", 1.0, 2),
        ],
        RunKind::Classify => &[
            ("train loss", "train_loss", 1.0, 4),
            ("train acc (%)", "train_accuracy", 100.0, 1),
            ("test OA (%)", "test_overall_accuracy", 100.0, 1),
            ("test mAcc (%)", "test_class_mean_accuracy", 100.0, 1),
            ("learning rate", "learning_rate", 1.0, 6),
            ("clouds/s", "clouds_per_s", 1.0, 2),
        ],
    }
}

fn epoch(line: &Value) -> Option<f64> {
    line.get("epoch").and_then(Value::as_f64)
}

/// Epochs where a field that drives the schedule changed: the learning rate, the confidence
/// weight `w` and the pose phase (estimator to refiner).
pub fn markers(lines: &[Value]) -> Vec<Marker> {
    let mut out = Vec::new();
    for pair in lines.windows(2) {
        let (before, now) = (&pair[0], &pair[1]);
        let Some(x) = epoch(now) else { continue };
        let mut what = Vec::new();
        if let (Some(a), Some(b)) = (before.get("phase"), now.get("phase"))
            && a != b
        {
            what.push(b.as_str().unwrap_or("phase").to_lowercase());
        }
        for (field, label) in [("learning_rate", "lr"), ("w", "w")] {
            let a = before.get(field).and_then(Value::as_f64);
            let b = now.get(field).and_then(Value::as_f64);
            if let (Some(a), Some(b)) = (a, b)
                && a != b
            {
                what.push(format!("{label} {b:.3e}"));
            }
        }
        if !what.is_empty() {
            out.push(Marker {
                x,
                label: what.join(", "),
            });
        }
    }
    out
}

/// The panels of a run's curves.
pub fn run_plots(kind: RunKind, lines: &[Value]) -> Vec<Plot> {
    let markers = markers(lines);
    panels(kind)
        .iter()
        .map(|(title, y_label, curves)| {
            let series = curves
                .iter()
                .map(|(label, field, factor)| Series {
                    label: label.to_string(),
                    points: lines
                        .iter()
                        .filter_map(|l| Some((epoch(l)?, l.get(*field)?.as_f64()? * factor)))
                        .collect(),
                })
                .collect();
            Plot::Line(LineChart {
                title: title.to_string(),
                x_label: "epoch".into(),
                y_label: y_label.to_string(),
                series,
                markers: markers.clone(),
                // Shares are drawn on their whole scale.
                y_range: (*y_label == "%").then_some((0.0, 100.0)),
                integer_x: true,
                ..Default::default()
            })
        })
        .collect()
}

/// Every metrics line of the run in `dir`, in order.
pub fn read_lines(dir: &Path) -> Result<Vec<Value>> {
    let path = dir.join(METRICS_FILE);
    let text = scenes::io::read_text(&path)?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| TrainError::Config {
                file: path.clone(),
                field: format!("line {}", i + 1),
                message: format!("expected one JSON object per line: {e}"),
            })
        })
        .collect()
}

/// Rewrites `dir/curves.svg` from the run's metrics lines.
pub fn write_curves(dir: &Path) -> Result<()> {
    let lines = read_lines(dir)?;
    let Some(kind) = lines.first().and_then(RunKind::of_line) else {
        return Ok(());
    };
    let svg = curves_svg(&run_plots(kind, &lines))?;
    scenes::io::write_atomic(&dir.join(CURVES_FILE), svg.as_bytes())?;
    Ok(())
}

/// Writes the report of the run in `run` into `out`; returns the page's path.
pub fn write_report(run: &Path, out: &Path) -> Result<PathBuf> {
    let lines = read_lines(run)?;
    let kind = lines
        .first()
        .and_then(RunKind::of_line)
        .ok_or_else(|| TrainError::Config {
            file: run.join(METRICS_FILE),
            field: "line 1".into(),
            message: "expected the metrics of a pose, seg or classify run (no epoch is recorded, \
                  or its fields are unknown)"
                .into(),
        })?;
    let config = scenes::io::read_text(&run.join(CONFIG_FILE))?;
    let config = serde_json::from_str::<Value>(&config)
        .ok()
        .and_then(|v| serde_json::to_string_pretty(&v).ok())
        .unwrap_or(config);
    let columns = columns(kind);
    let mut header = vec!["epoch".to_string()];
    header.extend(columns.iter().map(|c| c.0.to_string()));
    header.push("best".into());
    let rows = lines
        .iter()
        .map(|l| {
            let mut row = vec![epoch(l).map_or("-".into(), |e| e.to_string())];
            if let Some(phase) = l.get("phase").and_then(Value::as_str) {
                row[0] = format!("{} ({})", row[0], phase.to_lowercase());
            }
            for (_, field, factor, decimals) in columns {
                row.push(
                    l.get(*field)
                        .and_then(Value::as_f64)
                        .map_or("-".into(), |v| format!("{:.*}", *decimals, v * factor)),
                );
            }
            let best = l.get("best").and_then(Value::as_bool).unwrap_or(false);
            row.push(if best { "*".into() } else { String::new() });
            row
        })
        .collect();
    let name = pam_report::dataset::short_name(run);
    let page = RunPage {
        title: format!("Training run {name}"),
        notes: vec![format!(
            "A {} run: {} epochs recorded. Best epochs (lowest validation loss or distance, \
             highest accuracy) are starred; their weights are in best/.",
            kind.name(),
            lines.len()
        )],
        curves: run_plots(kind, &lines),
        summary_header: header,
        summary_rows: rows,
        config,
    };
    Ok(write_run_report(out, &page)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn pose_line(epoch: usize, lr: f64, phase: &str) -> Value {
        json!({"epoch": epoch, "phase": phase, "train_loss": 1.0 / epoch as f64,
               "train_distance_m": 0.02, "val_distance_m": 0.03, "val_pass_rate": 0.5,
               "learning_rate": lr, "w": 0.015, "best": epoch == 2})
    }

    #[test]
    fn kinds_are_told_apart_by_their_fields() {
        assert_eq!(
            RunKind::of_line(&pose_line(1, 1e-4, "Estimator")),
            Some(RunKind::Pose)
        );
        assert_eq!(
            RunKind::of_line(&json!({"epoch": 1, "val_ce": 0.3})),
            Some(RunKind::Seg)
        );
        assert_eq!(
            RunKind::of_line(&json!({"epoch": 1, "test_overall_accuracy": 0.9})),
            Some(RunKind::Classify)
        );
        assert_eq!(RunKind::of_line(&json!({"epoch": 1})), None);
    }

    #[test]
    fn schedule_changes_are_marked_where_they_happen() {
        let lines = vec![
            pose_line(1, 1e-4, "Estimator"),
            pose_line(2, 1e-4, "Estimator"),
            pose_line(3, 3e-5, "Estimator"),
            pose_line(4, 3e-5, "Refiner"),
        ];
        let m = markers(&lines);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].x, m[0].label.as_str()), (3.0, "lr 3.000e-5"));
        assert_eq!((m[1].x, m[1].label.as_str()), (4.0, "refiner"));
        let plots = run_plots(RunKind::Pose, &lines);
        assert_eq!(plots.len(), 3);
        let Plot::Line(distance) = &plots[1] else {
            panic!()
        };
        assert_eq!(distance.series[1].points[0], (1.0, 30.0));
    }

    #[test]
    fn the_report_shows_every_epoch_and_the_config() {
        let tmp = tempfile::tempdir().unwrap();
        let run = tmp.path().join("run");
        std::fs::create_dir_all(&run).unwrap();
        let lines: Vec<String> = (1..=3)
            .map(|e| pose_line(e, 1e-4, "Estimator").to_string())
            .collect();
        std::fs::write(run.join(METRICS_FILE), lines.join("\n") + "\n").unwrap();
        std::fs::write(run.join(CONFIG_FILE), r#"{"note": "<b>"}"#).unwrap();
        write_curves(&run).unwrap();
        assert!(run.join(CURVES_FILE).is_file());
        let index = write_report(&run, &tmp.path().join("report")).unwrap();
        let html = std::fs::read_to_string(index).unwrap();
        assert!(html.contains("<td>3 (estimator)</td>"));
        assert!(html.contains("&lt;b&gt;"));
        assert!(tmp.path().join("report").join(CURVES_FILE).is_file());
        std::fs::write(run.join(METRICS_FILE), "{\"epoch\": 1}\nnot json\n").unwrap();
        let err = write_report(&run, &tmp.path().join("r2"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("line 2"), "{err}");
    }
}
