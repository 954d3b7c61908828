//! The two benchmark protocols built on ADD / ADD-S distances (millimetres).
//!
//! A distance is `Option<f64>`: `None` is a missing estimate (no pose for a ground-truth
//! instance), which every protocol counts as a failure, as YCB_Video_toolbox does by setting
//! its distance to infinity. A NaN distance is treated the same way.
//!
//! - **LineMod** (DenseFusion's `eval_linemod.py`): an estimate passes when its distance
//!   (ADD, or ADD-S for symmetric objects) is below `0.1 x diameter`; accuracy is the share
//!   of passes. Unlike DenseFusion's script, which skips frames whose segmentation is empty,
//!   a missing estimate stays in the denominator.
//! - **YCB-Video** (YCB_Video_toolbox `evaluate_poses_keyframe.m`, `VOCap`): distances above
//!   0.1 m become infinite, the rest are sorted, the accuracy after the k-th is `k / n`, and
//!   the area under that curve up to 0.1 m, normalised to 1, is the AUC (reported x 100);
//!   also the share of ADD-S below 2 cm.
//!
//! All percentages are in [0, 100]; NaN for an empty set.

use serde::Serialize;

/// LineMod's pass threshold as a fraction of the model diameter.
pub const LINEMOD_DIAMETER_FRACTION: f64 = 0.1;
/// YCB_Video_toolbox's largest threshold of the accuracy curve (0.1 m), in millimetres.
pub const VOCAP_MAX_MM: f64 = 100.0;
/// The YCB-Video "ADD-S < 2 cm" threshold, in millimetres.
pub const YCB_ADI_THRESHOLD_MM: f64 = 20.0;

/// A usable distance: `None` for a missing estimate or NaN.
fn finite(d: Option<f64>) -> Option<f64> {
    d.filter(|d| !d.is_nan())
}

/// Whether one estimate passes LineMod's test: `distance < 0.1 x diameter` (strictly, as
/// DenseFusion's `dis < diameter[idx]`). A missing estimate fails.
pub fn linemod_passes(distance_mm: Option<f64>, diameter_mm: f64) -> bool {
    finite(distance_mm).is_some_and(|d| d < LINEMOD_DIAMETER_FRACTION * diameter_mm)
}

/// LineMod accuracy (%) of `distances_mm` (ADD, or ADD-S for symmetric objects) for a model
/// of `diameter_mm`.
pub fn linemod_accuracy_pct(distances_mm: &[Option<f64>], diameter_mm: f64) -> f64 {
    let passes = distances_mm
        .iter()
        .filter(|d| linemod_passes(**d, diameter_mm))
        .count();
    pct(passes, distances_mm.len())
}

/// The share (%) of distances strictly below `threshold_mm` (the toolbox's `d < 0.02`);
/// missing estimates count in the denominator.
pub fn share_below_pct(distances_mm: &[Option<f64>], threshold_mm: f64) -> f64 {
    let below = distances_mm
        .iter()
        .filter(|d| finite(**d).is_some_and(|d| d < threshold_mm))
        .count();
    pct(below, distances_mm.len())
}

/// YCB_Video_toolbox's VOCap AUC (%) of `distances_mm` with the curve up to
/// [`VOCAP_MAX_MM`].
///
/// The toolbox's formula, reproduced because the published numbers use it: with the finite
/// distances sorted, `d_1 <= ... <= d_m` (m <= n), and `d_0 = 0`, `d_(m+1) = 0.1 m`, the area
/// is `sum_k (d_k - d_(k-1)) * k/n` for k = 1..m, plus `(d_(m+1) - d_m) * m/n`. Each interval
/// is credited with the accuracy at its right end, so this is not the exact area under the
/// step curve (which would credit `[d_k, d_(k+1)]` with `k/n`): with one estimate at any
/// distance below 0.1 m the AUC is 100. (The toolbox's forward running maximum over
/// `k/n` is a no-op, since the accuracy only grows.) With no finite distance below 0.1 m
/// the toolbox fails on `prec(end)`; the AUC is then 0.
pub fn vocap_auc_pct(distances_mm: &[Option<f64>]) -> f64 {
    vocap_auc(distances_mm, VOCAP_MAX_MM) * 100.0
}

/// VOCap with the curve up to `max_mm`, as a fraction in [0, 1]; see [`vocap_auc_pct`].
pub fn vocap_auc(distances_mm: &[Option<f64>], max_mm: f64) -> f64 {
    let n = distances_mm.len();
    if n == 0 {
        return f64::NAN;
    }
    let mut kept: Vec<f64> = distances_mm
        .iter()
        .filter_map(|d| finite(*d))
        .filter(|d| *d <= max_mm)
        .collect();
    kept.sort_by(f64::total_cmp);
    let Some(&last) = kept.last() else {
        return 0.0;
    };
    let accuracy = |k: usize| k as f64 / n as f64;
    let mut area = 0.0;
    let mut previous = 0.0;
    for (i, &d) in kept.iter().enumerate() {
        // Zero-width steps (equal distances) add nothing, as the toolbox's `find` skips them.
        area += (d - previous) * accuracy(i + 1);
        previous = d;
    }
    area += (max_mm - last) * accuracy(kept.len());
    area / max_mm
}

/// The per-object (or pooled) figures of both protocols, percentages in [0, 100].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ProtocolScores {
    /// LineMod: ADD (ADD-S for symmetric objects) below 0.1 x diameter.
    pub lm_accuracy_pct: f64,
    /// YCB-Video: VOCap AUC of ADD-S.
    pub auc_adi_pct: f64,
    /// YCB-Video: VOCap AUC of ADD.
    pub auc_add_pct: f64,
    /// YCB-Video: ADD-S below 2 cm.
    pub adi_below_20mm_pct: f64,
}

impl ProtocolScores {
    /// The scores of one object's instances: `add_mm[i]` and `adi_mm[i]` are instance i's
    /// distances (`None`: missing). `symmetric` picks ADD-S for the LineMod test.
    pub fn of_object(
        add_mm: &[Option<f64>],
        adi_mm: &[Option<f64>],
        diameter_mm: f64,
        symmetric: bool,
    ) -> ProtocolScores {
        let lm = if symmetric { adi_mm } else { add_mm };
        ProtocolScores {
            lm_accuracy_pct: linemod_accuracy_pct(lm, diameter_mm),
            auc_adi_pct: vocap_auc_pct(adi_mm),
            auc_add_pct: vocap_auc_pct(add_mm),
            adi_below_20mm_pct: share_below_pct(adi_mm, YCB_ADI_THRESHOLD_MM),
        }
    }

    /// The scores of instances pooled over objects, as DenseFusion's "ALL" rows: the LineMod
    /// test is decided per instance against its own object's threshold (`lm_passes`), the
    /// curves use every distance.
    pub fn pooled(
        add_mm: &[Option<f64>],
        adi_mm: &[Option<f64>],
        lm_passes: &[bool],
    ) -> ProtocolScores {
        ProtocolScores {
            lm_accuracy_pct: pct(lm_passes.iter().filter(|p| **p).count(), lm_passes.len()),
            auc_adi_pct: vocap_auc_pct(adi_mm),
            auc_add_pct: vocap_auc_pct(add_mm),
            adi_below_20mm_pct: share_below_pct(adi_mm, YCB_ADI_THRESHOLD_MM),
        }
    }

    /// The mean of each figure over `scores` (the "mean over objects" rows of the papers).
    pub fn mean(scores: &[ProtocolScores]) -> ProtocolScores {
        let mean =
            |f: fn(&ProtocolScores) -> f64| scores.iter().map(f).sum::<f64>() / scores.len() as f64;
        ProtocolScores {
            lm_accuracy_pct: mean(|s| s.lm_accuracy_pct),
            auc_adi_pct: mean(|s| s.auc_adi_pct),
            auc_add_pct: mean(|s| s.auc_add_pct),
            adi_below_20mm_pct: mean(|s| s.adi_below_20mm_pct),
        }
    }
}

fn pct(count: usize, total: usize) -> f64 {
    if total == 0 {
        f64::NAN
    } else {
        count as f64 / total as f64 * 100.0
    }
}
