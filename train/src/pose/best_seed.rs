//! Restarts: one training config run with several seeds, the run with the lowest validation
//! distance kept.
//!
//! A CPU-sized run's result depends on its seed as much as on the network (`docs/train.md`:
//! 30-55 % under 0.1 d over five seeds of the same `quick` run), and a run keeps one core of
//! a CPU busy, so on a machine with several cores the runs of several seeds side by side cost
//! no more wall time than one. The choice is made on the validation split only.
//!
//! ```text
//! OUT/
//!   seed-0/ seed-1/ ...   one run folder per seed (run_dir's layout), with its train.log
//!   best/                 a copy of the chosen run's best/ weights
//!   restarts.json         every seed's best epoch and validation, and the chosen seed
//! ```
//!
//! This module reads finished runs and installs the choice; `pam-train pose --seeds` starts
//! the runs (one process each).

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::run::EpochMetrics;
use crate::error::{Result, TrainError};
use crate::run_dir::{METRICS_FILE, replace_dir};

/// The summary written beside the seeds' folders.
pub const RESTARTS_FILE: &str = "restarts.json";

/// The run folder of `seed` under `out`.
pub fn seed_dir(out: &Path, seed: u64) -> PathBuf {
    out.join(format!("seed-{seed}"))
}

/// One seed's run, by its `best/` weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedResult {
    pub seed: u64,
    /// The epoch whose weights `best/` holds.
    pub best_epoch: usize,
    /// Its mean validation distance (ADD, or ADD-S for symmetric objects), metres.
    pub val_distance_m: f64,
    /// Its validation samples under 0.1 x diameter.
    pub val_pass_rate: f64,
    /// Epochs the run logged.
    pub epochs: usize,
}

/// What `restarts.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RestartsSummary {
    pub seeds: Vec<SeedResult>,
    pub chosen_seed: u64,
}

/// The best epoch of the run in `run` (the last metrics line marked `best`), or `None` when
/// it has logged no epoch yet.
pub fn seed_result(run: &Path, seed: u64) -> Result<Option<SeedResult>> {
    let path = run.join(METRICS_FILE);
    if !path.exists() {
        return Ok(None);
    }
    let text = scenes::io::read_text(&path)?;
    let mut best = None;
    let mut epochs = 0;
    for (i, line) in text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
    {
        let m: EpochMetrics = serde_json::from_str(line).map_err(|e| TrainError::Config {
            file: path.clone(),
            field: format!("line {}", i + 1),
            message: format!("expected one epoch's metrics as JSON: {e}"),
        })?;
        epochs += 1;
        if m.best {
            best = Some(m);
        }
    }
    Ok(best.map(|m| SeedResult {
        seed,
        best_epoch: m.epoch,
        val_distance_m: m.val_distance_m,
        val_pass_rate: m.val_pass_rate,
        epochs,
    }))
}

/// The run with the lowest validation distance; on a tie the one listed first.
pub fn choose(results: &[SeedResult]) -> Option<&SeedResult> {
    results.iter().reduce(|best, r| {
        if r.val_distance_m < best.val_distance_m {
            r
        } else {
            best
        }
    })
}

/// Copies the chosen seed's `best/` to `out/best/` (replacing it whole, atomically) and
/// writes `restarts.json`. Returns the summary.
pub fn install_choice(out: &Path, results: Vec<SeedResult>) -> Result<RestartsSummary> {
    let chosen = choose(&results)
        .ok_or_else(|| TrainError::Invalid("no seed finished an epoch: nothing to choose".into()))?
        .seed;
    let from = seed_dir(out, chosen).join("best");
    replace_dir(&out.join("best"), |tmp| copy_dir(&from, tmp))?;
    let summary = RestartsSummary {
        seeds: results,
        chosen_seed: chosen,
    };
    let json = serde_json::to_vec_pretty(&summary).expect("the summary serialises");
    scenes::io::write_atomic(&out.join(RESTARTS_FILE), &json)?;
    Ok(summary)
}

fn copy_dir(from: &Path, to: &Path) -> Result<()> {
    fs::create_dir_all(to).map_err(|e| TrainError::io(to, e))?;
    for entry in fs::read_dir(from).map_err(|e| TrainError::io(from, e))? {
        let entry = entry.map_err(|e| TrainError::io(from, e))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        if src.is_dir() {
            copy_dir(&src, &dst)?;
        } else {
            fs::copy(&src, &dst).map_err(|e| TrainError::io(&src, e))?;
        }
    }
    Ok(())
}

impl RestartsSummary {
    /// One row per seed, the chosen one marked.
    pub fn table(&self) -> String {
        let mut s = String::from("seed  best epoch  val dist (mm)  val < 0.1d\n");
        for r in &self.seeds {
            s.push_str(&format!(
                "{:>4}  {:>10}  {:>13.1}  {:>9.1}%{}\n",
                r.seed,
                r.best_epoch,
                r.val_distance_m * 1000.0,
                r.val_pass_rate * 100.0,
                if r.seed == self.chosen_seed {
                    "  <- best/"
                } else {
                    ""
                }
            ));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(epoch: usize, dist: f64, best: bool) -> String {
        format!(
            r#"{{"epoch":{epoch},"phase":"estimator","train_loss":0.1,"train_distance_m":0.05,"val_distance_m":{dist},"val_pass_rate":0.{epoch},"val_samples":2,"learning_rate":0.0003,"w":0.015,"samples":4,"skipped":0,"samples_per_second":1.0,"seconds":1.0,"best":{best}}}"#
        )
    }

    fn fake_run(out: &Path, seed: u64, lines: &[String], weights: &[u8]) {
        let dir = seed_dir(out, seed);
        fs::create_dir_all(dir.join("best")).unwrap();
        fs::write(dir.join(METRICS_FILE), lines.join("\n") + "\n").unwrap();
        fs::write(dir.join("best/estimator.safetensors"), weights).unwrap();
    }

    /// The best line is the last one marked best, not the lowest distance logged: after a
    /// refiner phase starts, `best/` follows the refined distance.
    #[test]
    fn picks_the_seed_whose_best_weights_validate_lowest() {
        let out = tempfile::tempdir().unwrap();
        let out = out.path();
        fake_run(out, 0, &[line(1, 0.06, true), line(2, 0.04, true)], b"zero");
        let late = [
            line(1, 0.05, true),
            line(2, 0.03, false),
            line(3, 0.045, true),
        ];
        fake_run(out, 7, &late, b"seven");
        let results: Vec<SeedResult> = [0, 7]
            .iter()
            .map(|&s| seed_result(&seed_dir(out, s), s).unwrap().unwrap())
            .collect();
        assert_eq!(results[1].best_epoch, 3);
        assert_eq!(results[1].epochs, 3);
        assert_eq!(choose(&results).unwrap().seed, 0);

        let summary = install_choice(out, results).unwrap();
        assert_eq!(summary.chosen_seed, 0);
        assert_eq!(
            fs::read(out.join("best/estimator.safetensors")).unwrap(),
            b"zero"
        );
        let saved: RestartsSummary =
            serde_json::from_slice(&fs::read(out.join(RESTARTS_FILE)).unwrap()).unwrap();
        assert_eq!(saved, summary);
        assert!(summary.table().contains("<- best/"));

        // A better seed later replaces best/ whole.
        fake_run(out, 9, &[line(1, 0.02, true)], b"nine");
        let again: Vec<SeedResult> = [0, 7, 9]
            .iter()
            .map(|&s| seed_result(&seed_dir(out, s), s).unwrap().unwrap())
            .collect();
        assert_eq!(install_choice(out, again).unwrap().chosen_seed, 9);
        assert_eq!(
            fs::read(out.join("best/estimator.safetensors")).unwrap(),
            b"nine"
        );
    }

    #[test]
    fn ties_go_to_the_first_seed_and_runs_without_epochs_are_none() {
        let out = tempfile::tempdir().unwrap();
        let r = |seed, d| SeedResult {
            seed,
            best_epoch: 1,
            val_distance_m: d,
            val_pass_rate: 0.0,
            epochs: 1,
        };
        assert_eq!(choose(&[r(4, 0.03), r(2, 0.03)]).unwrap().seed, 4);
        assert!(choose(&[]).is_none());
        assert_eq!(seed_result(out.path(), 1).unwrap(), None);
        assert!(install_choice(out.path(), vec![]).is_err());
    }

    #[test]
    fn a_damaged_metrics_line_names_the_file_and_line() {
        let out = tempfile::tempdir().unwrap();
        fs::write(
            out.path().join(METRICS_FILE),
            line(1, 0.05, true) + "\n{oops\n",
        )
        .unwrap();
        let err = seed_result(out.path(), 0).unwrap_err().to_string();
        assert!(
            err.contains(METRICS_FILE) && err.contains("line 2"),
            "{err}"
        );
    }
}
