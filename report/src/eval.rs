//! The report of an evaluation: its tables, the accuracy-threshold curves (`curves.svg`: the
//! YCB-Video toolbox's VOCap curve of ADD(-S) against the threshold up to 10 cm, whose area is
//! the AUC of the tables, and the LineMod criterion's share against k x the diameter), the
//! rotation and translation error histograms (`errors.svg`) and the worst estimates drawn over
//! their frames. The inference crate computes the numbers and draws the frames.

use std::path::{Path, PathBuf};

use scenes::Result;

use crate::html::{Card, Page, Picture, write_report};
use crate::plot::{Plot, figure_svg};

/// A table with its heading.
#[derive(Debug, Clone, Default)]
pub struct Table {
    pub heading: String,
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

/// One of the worst estimates: its frame with the estimate drawn, as JPEG, and a caption.
#[derive(Debug, Clone)]
pub struct Worst {
    pub caption: String,
    pub jpeg: Vec<u8>,
}

/// What an evaluation's page shows.
#[derive(Debug, Clone, Default)]
pub struct EvalPage {
    pub title: String,
    pub notes: Vec<String>,
    pub tables: Vec<Table>,
    pub curves: Vec<Plot>,
    pub errors: Vec<Plot>,
    pub worst: Vec<Worst>,
}

/// The percentage of `values` at or below each threshold, as curve points `(threshold,
/// percent)`; a missing value (no estimate) never passes.
pub fn share_below(values: &[Option<f64>], thresholds: &[f64]) -> Vec<(f64, f64)> {
    let mut sorted: Vec<f64> = values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    sorted.sort_by(f64::total_cmp);
    let n = values.len().max(1) as f64;
    thresholds
        .iter()
        .map(|&t| {
            let below = sorted.partition_point(|&v| v <= t);
            (t, 100.0 * below as f64 / n)
        })
        .collect()
}

/// `steps + 1` evenly spaced thresholds from 0 to `max`.
pub fn thresholds(max: f64, steps: usize) -> Vec<f64> {
    let steps = steps.max(1);
    (0..=steps).map(|i| max * i as f64 / steps as f64).collect()
}

/// Writes the evaluation's report folder `out`.
pub fn write_eval_report(out: &Path, eval: &EvalPage) -> Result<PathBuf> {
    let mut page = Page::new(&eval.title);
    for note in &eval.notes {
        page.paragraph(note);
    }
    for t in &eval.tables {
        page.heading(2, &t.heading);
        let header: Vec<&str> = t.header.iter().map(String::as_str).collect();
        page.table(&header, &t.rows);
    }
    let mut files = vec![
        (
            "curves.svg".to_string(),
            figure_svg(&eval.curves, 2)?.into_bytes(),
        ),
        (
            "errors.svg".to_string(),
            figure_svg(&eval.errors, 2)?.into_bytes(),
        ),
    ];
    page.heading(2, "Accuracy against the threshold");
    page.figure(
        "curves.svg",
        "Share of instances (%) whose ADD(-S) is at most the threshold: against the distance \
         up to 10 cm (the area under it is the AUC of the table) and against k x the \
         diameter (LineMod's criterion is k = 0.1).",
    );
    page.heading(2, "Errors");
    page.figure(
        "errors.svg",
        "Rotation error (degrees) and translation error (mm) of every estimate.",
    );
    if !eval.worst.is_empty() {
        page.heading(2, "Worst estimates");
        page.note("The estimates with the largest ADD(-S) relative to the object's diameter, drawn in colour over their frames (ground truth lighter).");
        let mut cards = Vec::new();
        for (i, w) in eval.worst.iter().enumerate() {
            let name = format!("worst/{i:02}.jpg");
            cards.push(Card {
                pictures: vec![Picture {
                    src: name.clone(),
                    alt: w.caption.clone(),
                }],
                caption: w.caption.clone(),
                tags: Vec::new(),
            });
            files.push((name, w.jpeg.clone()));
        }
        page.grid(&cards, None, true);
    }
    write_report(out, &page, &files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn share_below_counts_missing_estimates_as_failures() {
        let values = [Some(5.0), Some(15.0), None, Some(f64::NAN)];
        let curve = share_below(&values, &[0.0, 5.0, 10.0, 20.0]);
        assert_eq!(
            curve,
            vec![(0.0, 0.0), (5.0, 25.0), (10.0, 25.0), (20.0, 50.0)]
        );
        assert_eq!(thresholds(100.0, 4), vec![0.0, 25.0, 50.0, 75.0, 100.0]);
    }
}
