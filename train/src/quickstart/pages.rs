//! What the quickstart writes for people: `eval.md` with the poses scored from the ground-truth
//! masks and from the network's own masks side by side, and the segmentation's IoUs; and the
//! `report/` folder, one page linking the dataset, run and evaluation reports.

use std::path::{Path, PathBuf};

use pam_infer::eval::EvalReport;
use pam_infer::eval_report::{EvalPageOptions, write_eval_page};
use pam_infer::seg_eval::SegReport;
use pam_report::dataset::{DatasetReportOptions, catalogue_labels, write_dataset_report};
use pam_report::html::{Page, write_report};
use scenes::Catalogue;
use scenes::bop::BopSplit;

use crate::error::Result;

fn pct(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.2}")
    } else {
        "-".into()
    }
}

/// The rows of the side-by-side table: object, instances, then ADD(-S) < 0.1 d and ADD-S AUC
/// with ground-truth masks and with predicted masks; MEAN and ALL last.
/// `star` marks symmetric objects (`\*` in Markdown, `*` in HTML).
pub fn side_by_side(gt: &EvalReport, predicted: &EvalReport, star: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for o in &gt.objects {
        let p = predicted.objects.iter().find(|p| p.obj_id == o.obj_id);
        let star = if o.symmetric { star } else { "" };
        rows.push(vec![
            format!("{}{star}", scenes::model::object_label(o.obj_id, &o.name)),
            o.instances.to_string(),
            pct(o.scores.lm_accuracy_pct),
            p.map_or("-".into(), |p| pct(p.scores.lm_accuracy_pct)),
            pct(o.scores.auc_adi_pct),
            p.map_or("-".into(), |p| pct(p.scores.auc_adi_pct)),
        ]);
    }
    for (name, g, p) in [
        ("MEAN", &gt.mean, &predicted.mean),
        ("ALL", &gt.all, &predicted.all),
    ] {
        rows.push(vec![
            name.to_string(),
            gt.instances.to_string(),
            pct(g.lm_accuracy_pct),
            pct(p.lm_accuracy_pct),
            pct(g.auc_adi_pct),
            pct(p.auc_adi_pct),
        ]);
    }
    rows
}

const SIDE_BY_SIDE_HEADER: [&str; 6] = [
    "Object",
    "Instances",
    "ADD(-S) < 0.1 d (%), true masks",
    "ADD(-S) < 0.1 d (%), predicted masks",
    "ADD-S AUC (%), true masks",
    "ADD-S AUC (%), predicted masks",
];

/// Every heading of `markdown` one level deeper (to nest a report under another heading).
fn nested(markdown: &str) -> String {
    markdown
        .lines()
        .map(|l| {
            if l.starts_with('#') {
                format!("#{l}\n")
            } else {
                format!("{l}\n")
            }
        })
        .collect()
}

/// `eval.md`: the comparison, the segmentation, then both evaluations in full.
pub fn eval_markdown(gt: &EvalReport, predicted: &EvalReport, seg: &SegReport) -> String {
    let mut s = String::from("# Quickstart evaluation\n\n");
    s += &format!(
        "The test split's {} instances, estimated by the trained network from the ground-truth \
         visible masks (`pam-infer run --masks visib`) and from the trained segmentation's own \
         masks, as a deployed system has no others (`--masks segment`); {} instances got no \
         estimate from the predicted masks and fail.\n\n",
        gt.instances, predicted.missing
    );
    s += &format!("| {} |\n", SIDE_BY_SIDE_HEADER.join(" | "));
    s += "|---|---:|---:|---:|---:|---:|\n";
    for row in side_by_side(gt, predicted, "\\*") {
        s += &format!("| {} |\n", row.join(" | "));
    }
    s += "\n";
    s += &nested(&seg.to_markdown());
    s += "\n## With ground-truth masks\n\n";
    s += &nested(&nested(&gt.to_markdown()));
    s += "\n## With the segmentation's masks\n\n";
    s += &nested(&nested(&predicted.to_markdown()));
    s
}

/// What the quickstart's report folder is made from.
pub struct Reports<'a> {
    pub out: &'a Path,
    pub train_split: &'a Path,
    pub pose_run: &'a Path,
    pub seg_run: &'a Path,
    pub test: &'a BopSplit,
    pub catalogue: &'a Catalogue,
    pub eval: &'a EvalReport,
    pub eval_segmented: &'a EvalReport,
    pub segmentation: &'a SegReport,
}

/// Writes `out/{dataset,pose-run,seg-run,eval,eval-segmented}/` and `out/index.html`, which
/// links them; returns the index.
pub fn write_reports(r: &Reports) -> Result<PathBuf> {
    let (names, diameters_mm) = catalogue_labels(r.catalogue);
    let dataset = write_dataset_report(
        r.train_split,
        &r.out.join("dataset"),
        &DatasetReportOptions {
            names,
            diameters_mm,
            ..Default::default()
        },
    )?;
    crate::curves::write_report(r.pose_run, &r.out.join("pose-run"))?;
    crate::curves::write_report(r.seg_run, &r.out.join("seg-run"))?;
    for (dir, report, title) in [
        ("eval", r.eval, "Evaluation with the ground-truth masks"),
        (
            "eval-segmented",
            r.eval_segmented,
            "Evaluation with the segmentation's masks",
        ),
    ] {
        let options = EvalPageOptions {
            title: title.into(),
            ..Default::default()
        };
        write_eval_page(report, r.test, r.catalogue, &r.out.join(dir), &options)?;
    }

    let mut page = Page::new("Quickstart");
    page.paragraph(
        "The built-in banana, clamp and drill: rendered, the CPU-sized PAM network and \
         segmentation trained, the test split's poses estimated from the ground-truth masks \
         and from the segmentation's own masks.",
    );
    page.table(
        &SIDE_BY_SIDE_HEADER,
        &side_by_side(r.eval, r.eval_segmented, " *"),
    );
    let seg = r.segmentation;
    let iou = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.3}"));
    let mut seg_rows: Vec<Vec<String>> = seg
        .classes
        .iter()
        .map(|c| vec![c.name.clone(), iou(seg.iou(c))])
        .collect();
    seg_rows.push(vec!["mean (objects)".into(), iou(seg.mean_iou())]);
    seg_rows.push(vec!["pixel accuracy".into(), iou(seg.pixel_accuracy())]);
    page.heading(2, "Segmentation on the test frames");
    page.table(&["class", "IoU"], &seg_rows);
    page.heading(2, "Reports");
    page.links(&[
        (
            "dataset/index.html".into(),
            "training data".into(),
            format!(
                "{} frames, {} instances: distributions and frames with their ground truth",
                dataset.stats.frames, dataset.stats.instances
            ),
        ),
        (
            "pose-run/index.html".into(),
            "pose training".into(),
            "curves, every epoch, the config".into(),
        ),
        (
            "seg-run/index.html".into(),
            "segmentation training".into(),
            "curves, every epoch, the config".into(),
        ),
        (
            "eval/index.html".into(),
            "evaluation, ground-truth masks".into(),
            "figures, accuracy-threshold curves, errors, the worst estimates".into(),
        ),
        (
            "eval-segmented/index.html".into(),
            "evaluation, the segmentation's masks".into(),
            "the same for a deployed system".into(),
        ),
    ]);
    Ok(write_report(r.out, &page, &[])?)
}
