//! The paper's ablation (Table II): the base network, CAP only, GAP only and CAP + GAP at
//! r = 16, then the reduction-ratio sweep r = 4 ... 64, each trained with the same config,
//! data and seed, and one table of their best validation figures.
//!
//! Every variant is its own run folder under the ablation folder, so an interrupted ablation
//! continues where it stopped (finished variants are read back, not retrained).

use std::path::Path;

use burn::prelude::*;
use pam_infer::model::{PamConfig, PamPaths};
use pam_infer::weights::named::trainable_params;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::pose::{PoseRunData, PoseTrainingConfig, run_pose_training};
use crate::run_dir::CONFIG_FILE;

/// One row of the ablation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Variant {
    /// Folder and row name (`base`, `cap`, `gap`, `cap+gap`, `r4`, ...).
    pub name: String,
    pub paths: PamPaths,
    pub reduction: usize,
}

/// Table II's four rows at r = 16, then the sweep of r with both paths.
pub fn table_ii_variants() -> Vec<Variant> {
    let v = |name: &str, paths, reduction| Variant {
        name: name.into(),
        paths,
        reduction,
    };
    vec![
        v("base", PamPaths::None, 16),
        v("cap", PamPaths::ChannelOnly, 16),
        v("gap", PamPaths::GeometricOnly, 16),
        v("cap+gap", PamPaths::Both, 16),
        v("r4", PamPaths::Both, 4),
        v("r8", PamPaths::Both, 8),
        v("r32", PamPaths::Both, 32),
        v("r64", PamPaths::Both, 64),
    ]
}

/// A variant's outcome.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct VariantResult {
    pub variant: Variant,
    /// Trainable parameters of the estimator.
    pub parameters: usize,
    pub best_distance_m: Option<f64>,
    pub best_pass_rate: Option<f64>,
    pub epochs: usize,
}

/// `base` with the variant's PAM settings.
pub fn variant_config(base: &PoseTrainingConfig, v: &Variant) -> PoseTrainingConfig {
    let mut c = base.clone();
    let pam = PamConfig {
        paths: v.paths,
        reduction: v.reduction,
        ..base.estimator.pam.clone()
    };
    c.estimator.pam = pam.clone();
    c.refiner.pam = pam;
    c.preset = format!("{} ({})", base.preset, v.name);
    c
}

/// Trains every variant into `out/<name>/` (resuming those already started) and writes
/// `out/ablation.md` and `out/ablation.json`.
pub fn run_ablation(
    base: &PoseTrainingConfig,
    variants: &[Variant],
    data: &PoseRunData<'_>,
    out: &Path,
    device: Device,
    progress: bool,
) -> Result<Vec<VariantResult>> {
    let mut results = Vec::new();
    for v in variants {
        let config = variant_config(base, v);
        let dir = out.join(&v.name);
        let resume = dir.join(CONFIG_FILE).is_file();
        tracing::info!("ablation: {} ({:?}, r = {})", v.name, v.paths, v.reduction);
        let parameters = trainable_params(&config.estimator.init(&pam_infer::backend::cpu()));
        let summary =
            run_pose_training(config, data, &dir, resume, vec![device.clone()], progress)?;
        results.push(VariantResult {
            variant: v.clone(),
            parameters,
            best_distance_m: summary.best_distance_m,
            best_pass_rate: summary.best_pass_rate,
            epochs: base.epochs,
        });
        let json = serde_json::to_vec_pretty(&results).expect("results serialise");
        scenes::io::write_atomic(&out.join("ablation.json"), &json)?;
        scenes::io::write_atomic(&out.join("ablation.md"), table(&results).as_bytes())?;
    }
    Ok(results)
}

/// The Markdown table of the results.
pub fn table(results: &[VariantResult]) -> String {
    let mut s = String::from(
        "| variant | paths | r | parameters | best val distance (mm) | val < 0.1 d (%) |\n\
         |---|---|---:|---:|---:|---:|\n",
    );
    for r in results {
        let paths = serde_json::to_value(r.variant.paths)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let r_col = if r.variant.paths == PamPaths::None {
            "-".to_string()
        } else {
            r.variant.reduction.to_string()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} |\n",
            r.variant.name,
            paths,
            r_col,
            r.parameters,
            r.best_distance_m
                .map_or("-".into(), |d| format!("{:.1}", d * 1000.0)),
            r.best_pass_rate
                .map_or("-".into(), |p| format!("{:.1}", p * 100.0)),
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn variants_set_the_pam_of_both_networks() {
        let base = PoseTrainingConfig::preset("quick", 3).unwrap();
        let vs = table_ii_variants();
        assert_eq!(vs.len(), 8);
        let gap = variant_config(&base, &vs[2]);
        assert_eq!(gap.estimator.pam.paths, PamPaths::GeometricOnly);
        assert_eq!(gap.refiner.pam.paths, PamPaths::GeometricOnly);
        let r64 = variant_config(&base, &vs[7]);
        assert_eq!(r64.estimator.pam.reduction, 64);
        // Everything else is the base config's.
        assert_eq!(r64.learning_rate, base.learning_rate);
        assert_eq!(r64.samples, base.samples);
    }

    #[test]
    fn the_table_has_a_row_per_variant() {
        let rows: Vec<VariantResult> = table_ii_variants()
            .into_iter()
            .map(|variant| VariantResult {
                variant,
                parameters: 10,
                best_distance_m: Some(0.0123),
                best_pass_rate: None,
                epochs: 1,
            })
            .collect();
        let t = table(&rows);
        assert_eq!(t.lines().count(), 2 + 8);
        assert!(t.contains("| base | none | - | 10 | 12.3 | - |"), "{t}");
        assert!(t.contains("| r32 | both | 32 |"), "{t}");
    }
}
