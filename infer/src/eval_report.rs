//! An evaluation as an HTML page ([`pam_report::eval`]): the figures of [`EvalReport`] per
//! object with the same numbers as its Markdown, the accuracy-threshold curves per object
//! (ADD-S and ADD against the threshold up to 10 cm, the YCB-Video toolbox's VOCap curves
//! whose areas are the AUCs; ADD(-S) against k x the diameter, LineMod's test at k = 0.1),
//! the rotation and translation error histograms, and the worst estimates drawn over their
//! frames.

use std::path::{Path, PathBuf};

use pam_report::eval::{EvalPage, Table, Worst, share_below, thresholds, write_eval_report};
use pam_report::plot::{Histogram, LineChart, Marker, Plot, Series};
use scenes::Catalogue;
use scenes::bop::{BopSplit, PoseEstimate};

use crate::Result;
use crate::eval::{EvalReport, InstanceResult};
use crate::overlay::{OverlayOptions, overlay_image};

/// What the evaluation page shows besides the figures.
#[derive(Debug, Clone)]
pub struct EvalPageOptions {
    pub title: String,
    /// Worst estimates drawn over their frames.
    pub worst: usize,
    /// Width of those pictures, pixels.
    pub picture_width: u32,
}

impl Default for EvalPageOptions {
    fn default() -> Self {
        EvalPageOptions {
            title: "Evaluation".into(),
            worst: 8,
            picture_width: 640,
        }
    }
}

/// The distance the LineMod test uses for `r`: ADD-S for symmetric objects, else ADD.
fn lm_distance(r: &InstanceResult, symmetric: bool) -> Option<f64> {
    if symmetric { r.adi_mm } else { r.add_mm }
}

fn figure(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "-".into()
    }
}

/// The figures table, one row per object then MEAN and ALL, formatted as `to_markdown`'s.
fn figures_table(report: &EvalReport) -> Table {
    let row = |name: String, n: usize, missing: usize, s: &crate::metrics::ProtocolScores| {
        vec![
            name,
            n.to_string(),
            missing.to_string(),
            figure(s.lm_accuracy_pct),
            figure(s.auc_adi_pct),
            figure(s.auc_add_pct),
            figure(s.adi_below_20mm_pct),
        ]
    };
    let mut rows: Vec<Vec<String>> = report
        .objects
        .iter()
        .map(|o| {
            let star = if o.symmetric { " *" } else { "" };
            let label = scenes::model::object_label(o.obj_id, &o.name);
            row(format!("{label}{star}"), o.instances, o.missing, &o.scores)
        })
        .collect();
    rows.push(row(
        "MEAN".into(),
        report.instances,
        report.missing,
        &report.mean,
    ));
    rows.push(row(
        "ALL".into(),
        report.instances,
        report.missing,
        &report.all,
    ));
    Table {
        heading: "Figures".into(),
        header: [
            "object",
            "instances",
            "missing",
            "ADD(-S) < 0.1 d (%)",
            "ADD-S AUC (%)",
            "ADD AUC (%)",
            "ADD-S < 2 cm (%)",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    }
}

fn curves(report: &EvalReport) -> Vec<Plot> {
    let cm = thresholds(10.0, 100);
    let k = thresholds(0.3, 60);
    let per_object = |f: &dyn Fn(&InstanceResult, bool, f64) -> Option<f64>, t: &[f64]| {
        report
            .objects
            .iter()
            .map(|o| {
                let values: Vec<Option<f64>> = report
                    .per_instance
                    .iter()
                    .filter(|r| r.obj_id == o.obj_id)
                    .map(|r| f(r, o.symmetric, o.diameter_mm))
                    .collect();
                Series {
                    label: o.name.clone(),
                    points: share_below(&values, t),
                }
            })
            .collect::<Vec<_>>()
    };
    let chart = |title: &str, x_label: &str, series, x_max, marker: Option<(f64, &str)>| {
        Plot::Line(LineChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: "instances within (%)".into(),
            series,
            x_range: Some((0.0, x_max)),
            y_range: Some((0.0, 100.0)),
            integer_x: false,
            markers: marker
                .map(|(x, label)| Marker {
                    x,
                    label: label.into(),
                })
                .into_iter()
                .collect(),
        })
    };
    vec![
        chart(
            "ADD-S (VOCap curve; its area is the ADD-S AUC)",
            "threshold (cm)",
            per_object(&|r, _, _| r.adi_mm.map(|d| d / 10.0), &cm),
            10.0,
            Some((2.0, "2 cm")),
        ),
        chart(
            "ADD (VOCap curve; its area is the ADD AUC)",
            "threshold (cm)",
            per_object(&|r, _, _| r.add_mm.map(|d| d / 10.0), &cm),
            10.0,
            None,
        ),
        chart(
            "ADD(-S) against k x the diameter (LineMod: k = 0.1)",
            "k",
            per_object(&|r, sym, d| lm_distance(r, sym).map(|x| x / d), &k),
            0.3,
            Some((0.1, "0.1 d")),
        ),
    ]
}

fn error_histograms(report: &EvalReport) -> Vec<Plot> {
    let rot: Vec<f64> = report
        .per_instance
        .iter()
        .filter_map(|r| r.rot_err_deg)
        .collect();
    let trans: Vec<f64> = report
        .per_instance
        .iter()
        .filter_map(|r| r.trans_err_mm)
        .collect();
    let mut sorted = trans.clone();
    sorted.sort_by(f64::total_cmp);
    // The range covers 95 % of the estimates (at least 50 mm); the rest gather in the last bin.
    let p95 = sorted.get(sorted.len() * 95 / 100).copied().unwrap_or(50.0);
    let top = (p95 / 10.0).ceil().max(5.0) * 10.0;
    vec![
        Plot::Histogram(Histogram::of(
            "rotation error (symmetries not removed)",
            "degrees",
            &rot,
            0.0,
            180.0,
            36,
        )),
        Plot::Histogram(Histogram::of(
            "translation error (the last bin holds the rest)",
            "mm",
            &trans,
            0.0,
            top,
            40,
        )),
    ]
}

/// The `n` estimated instances with the largest LineMod distance relative to the diameter.
fn worst_instances(report: &EvalReport, n: usize) -> Vec<(&InstanceResult, f64)> {
    let mut scored: Vec<(&InstanceResult, f64)> = report
        .per_instance
        .iter()
        .filter_map(|r| {
            let o = report.objects.iter().find(|o| o.obj_id == r.obj_id)?;
            Some((r, lm_distance(r, o.symmetric)? / o.diameter_mm))
        })
        .collect();
    scored.sort_by(|a, b| b.1.total_cmp(&a.1));
    scored.truncate(n);
    scored
}

/// Writes the page of `report` (scored on `split` with `catalogue`) into `out`; returns the
/// page's path.
pub fn write_eval_page(
    report: &EvalReport,
    split: &BopSplit,
    catalogue: &Catalogue,
    out: &Path,
    options: &EvalPageOptions,
) -> Result<PathBuf> {
    let mut worst = Vec::new();
    for (r, relative) in worst_instances(report, options.worst) {
        let Some(pose) = r.estimate else { continue };
        let estimate = PoseEstimate {
            scene_id: r.scene_id,
            im_id: r.im_id,
            obj_id: r.obj_id,
            score: r.score.unwrap_or(0.0),
            pose,
            time_s: -1.0,
        };
        let scene = split.scene(r.scene_id)?;
        let drawn = overlay_image(
            &scene,
            r.im_id,
            &[&estimate],
            catalogue,
            true,
            &OverlayOptions::default(),
        )?;
        let name = catalogue.get(r.obj_id).map_or("?", |m| m.name.as_str());
        worst.push(Worst {
            caption: format!(
                "{name}, scene {}, image {}: ADD(-S) {:.2} x the diameter, rotation error \
                 {:.1} deg, translation error {:.1} mm",
                r.scene_id,
                r.im_id,
                relative,
                r.rot_err_deg.unwrap_or(f64::NAN),
                r.trans_err_mm.unwrap_or(f64::NAN)
            ),
            jpeg: pam_report::thumbs::jpeg_thumbnail(&drawn, options.picture_width)?,
        });
    }
    let page = EvalPage {
        title: options.title.clone(),
        notes: vec![format!(
            "{} ground-truth instances, {} without an estimate; {} estimates unused. * \
             symmetric: ADD-S in the LineMod test. MEAN: over objects; ALL: over instances. \
             A missing estimate fails.",
            report.instances, report.missing, report.unused_estimates
        )],
        tables: vec![figures_table(report)],
        curves: curves(report),
        errors: error_histograms(report),
        worst,
    };
    Ok(write_eval_report(out, &page)?)
}
