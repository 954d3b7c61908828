//! A training run's folder: the config it was started with, metrics as JSON lines, one
//! checkpoint per epoch (written whole or not at all) and the exported weights.
//!
//! ```text
//! runs/NAME/
//!   config.json            the training config (what `--resume` continues with)
//!   metrics.jsonl          one JSON object per epoch
//!   curves.svg             the metrics plotted, redrawn after every epoch
//!   checkpoints/epoch-0007/  networks, optimiser, state.json; the newest few are kept
//!   best/                  a pam-infer weights folder: the best validation so far
//!   last/                  a pam-infer weights folder: the latest epoch
//! ```
//!
//! A checkpoint is written into a temporary folder and renamed into place, so a run killed at
//! any moment leaves the previous checkpoint intact, and `--resume` continues from the newest
//! complete one: epoch boundaries are the resume points.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Result, TrainError};

pub const CONFIG_FILE: &str = "config.json";
pub const METRICS_FILE: &str = "metrics.jsonl";
pub const STATE_FILE: &str = "state.json";
const CHECKPOINTS: &str = "checkpoints";
/// Complete checkpoints kept besides `best/` (older ones are removed).
const KEEP: usize = 2;

/// An open run folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    root: PathBuf,
}

impl RunDir {
    /// Starts a new run in `root`, writing `config`. Fails when `root` already holds a run
    /// (its config), so a finished run is never overwritten by accident.
    pub fn create<C: Serialize>(root: &Path, config: &C) -> Result<Self> {
        let config_path = root.join(CONFIG_FILE);
        if config_path.exists() {
            return Err(TrainError::Config {
                file: config_path,
                field: "run folder".into(),
                message: "already holds a run; pass --resume to continue it, or choose another \
                          --out"
                    .into(),
            });
        }
        fs::create_dir_all(root).map_err(|e| TrainError::io(root, e))?;
        let json = serde_json::to_vec_pretty(config).expect("configs serialise");
        scenes::io::write_atomic(&config_path, &json)?;
        Ok(RunDir {
            root: root.to_path_buf(),
        })
    }

    /// Opens an existing run to resume it; returns the folder and its config.
    pub fn open<C: DeserializeOwned>(root: &Path) -> Result<(Self, C)> {
        Self::open_upgraded(root, |_| {})
    }

    /// [`open`](Self::open), with `upgrade` giving an older `config.json` the fields added
    /// since (e.g. [`crate::pose::PoseTrainingConfig::upgrade_json`]).
    pub fn open_upgraded<C: DeserializeOwned>(
        root: &Path,
        upgrade: impl FnOnce(&mut serde_json::Value),
    ) -> Result<(Self, C)> {
        let config_path = root.join(CONFIG_FILE);
        if !config_path.is_file() {
            return Err(TrainError::Config {
                file: config_path,
                field: "run folder".into(),
                message: "no run to resume here (config.json is missing)".into(),
            });
        }
        let config = scenes::io::read_json_upgraded(&config_path, upgrade)?;
        let run = RunDir {
            root: root.to_path_buf(),
        };
        run.remove_stale_temps()?;
        Ok((run, config))
    }

    /// Opens the run in `root` to resume it with `asked`, which must be the config the run was
    /// started with but for `epochs` ([`check_resume_config`]); a changed `epochs` is written
    /// back to `config.json`. `upgrade` gives an older `config.json` the fields added since.
    pub fn resume_with<C: Serialize + DeserializeOwned>(
        root: &Path,
        asked: &C,
        upgrade: impl FnOnce(&mut serde_json::Value),
    ) -> Result<Self> {
        let (run, saved): (RunDir, C) = Self::open_upgraded(root, upgrade)?;
        let config_path = root.join(CONFIG_FILE);
        check_resume_config(&saved, asked, &config_path)?;
        let asked_json = serde_json::to_value(asked).expect("configs serialise");
        if serde_json::to_value(&saved).expect("configs serialise") != asked_json {
            let json = serde_json::to_vec_pretty(asked).expect("configs serialise");
            scenes::io::write_atomic(&config_path, &json)?;
        }
        Ok(run)
    }

    /// Removes what a killed process left half-written: hidden `.NAME.*.tmp` files and folders
    /// (checkpoints, weights folders, atomic writes) in the run folder and in `checkpoints/`.
    /// Only a resume calls it, and one run folder has one writing process at a time.
    fn remove_stale_temps(&self) -> Result<()> {
        for dir in [self.root.clone(), self.checkpoints()] {
            if !dir.is_dir() {
                continue;
            }
            for entry in fs::read_dir(&dir).map_err(|e| TrainError::io(&dir, e))? {
                let path = entry.map_err(|e| TrainError::io(&dir, e))?.path();
                let name = path.file_name().unwrap_or_default().to_string_lossy();
                if !(name.starts_with('.') && name.ends_with(".tmp")) {
                    continue;
                }
                let removed = if path.is_dir() {
                    fs::remove_dir_all(&path)
                } else {
                    fs::remove_file(&path)
                };
                removed.map_err(|e| TrainError::io(&path, e))?;
                tracing::info!("removed {}, left by a killed run", path.display());
            }
        }
        Ok(())
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// `best/` or `last/`: the exported weights folders.
    pub fn weights_dir(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }

    /// Appends one metrics line (and flushes it).
    pub fn log_metrics<T: Serialize>(&self, line: &T) -> Result<()> {
        let path = self.root.join(METRICS_FILE);
        let mut f = fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&path)
            .map_err(|e| TrainError::io(&path, e))?;
        let mut text = serde_json::to_string(line).expect("metrics serialise");
        text.push('\n');
        f.write_all(text.as_bytes())
            .map_err(|e| TrainError::io(&path, e))?;
        f.flush().map_err(|e| TrainError::io(&path, e))
    }

    /// Drops the metric lines written after `epoch` (`"epoch"` field), so a resumed run's log
    /// has each epoch once even when the process died between the log and the checkpoint.
    pub fn truncate_metrics_after(&self, epoch: usize) -> Result<()> {
        let path = self.root.join(METRICS_FILE);
        if !path.exists() {
            return Ok(());
        }
        let text = scenes::io::read_text(&path)?;
        let kept: String = text
            .lines()
            .filter(|l| {
                serde_json::from_str::<serde_json::Value>(l)
                    .ok()
                    .and_then(|v| v.get("epoch").and_then(|e| e.as_u64()))
                    .is_some_and(|e| e as usize <= epoch)
            })
            .map(|l| format!("{l}\n"))
            .collect();
        scenes::io::write_atomic(&path, kept.as_bytes())?;
        Ok(())
    }

    fn checkpoints(&self) -> PathBuf {
        self.root.join(CHECKPOINTS)
    }

    /// The complete checkpoints, `(epoch, folder)`, oldest first.
    pub fn list_checkpoints(&self) -> Result<Vec<(usize, PathBuf)>> {
        let dir = self.checkpoints();
        if !dir.is_dir() {
            return Ok(Vec::new());
        }
        let mut out = Vec::new();
        for entry in fs::read_dir(&dir).map_err(|e| TrainError::io(&dir, e))? {
            let entry = entry.map_err(|e| TrainError::io(&dir, e))?;
            let name = entry.file_name().to_string_lossy().to_string();
            if let Some(epoch) = name.strip_prefix("epoch-").and_then(|n| n.parse().ok())
                && entry.path().join(STATE_FILE).is_file()
            {
                out.push((epoch, entry.path()));
            }
        }
        out.sort();
        Ok(out)
    }

    /// The newest complete checkpoint's epoch, folder and state.
    pub fn latest_checkpoint<S: DeserializeOwned>(&self) -> Result<Option<(usize, PathBuf, S)>> {
        match self.list_checkpoints()?.pop() {
            Some((epoch, dir)) => {
                let state = scenes::io::read_json(&dir.join(STATE_FILE))?;
                Ok(Some((epoch, dir, state)))
            }
            None => Ok(None),
        }
    }

    /// Writes the checkpoint of `epoch`: `fill` writes the networks and the optimiser into the
    /// folder it is given, then `state` is written as `state.json`, then the folder is renamed
    /// into place. Older checkpoints beyond the newest few are removed.
    pub fn write_checkpoint<S: Serialize>(
        &self,
        epoch: usize,
        state: &S,
        fill: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<PathBuf> {
        let dir = self.checkpoints();
        let final_dir = dir.join(format!("epoch-{epoch:04}"));
        let tmp = dir.join(format!(".epoch-{epoch:04}.{}.tmp", std::process::id()));
        if tmp.exists() {
            fs::remove_dir_all(&tmp).map_err(|e| TrainError::io(&tmp, e))?;
        }
        fs::create_dir_all(&tmp).map_err(|e| TrainError::io(&tmp, e))?;
        fill(&tmp)?;
        let json = serde_json::to_vec_pretty(state).expect("states serialise");
        scenes::io::write_atomic(&tmp.join(STATE_FILE), &json)?;
        if final_dir.exists() {
            fs::remove_dir_all(&final_dir).map_err(|e| TrainError::io(&final_dir, e))?;
        }
        fs::rename(&tmp, &final_dir).map_err(|e| TrainError::io(&final_dir, e))?;
        let all = self.list_checkpoints()?;
        for (_, old) in all.iter().take(all.len().saturating_sub(KEEP)) {
            fs::remove_dir_all(old).map_err(|e| TrainError::io(old, e))?;
        }
        Ok(final_dir)
    }

    /// Replaces the weights folder `name` (`best`, `last`) by what `fill` writes, atomically
    /// (a temporary folder renamed over the old one).
    pub fn replace_weights(
        &self,
        name: &str,
        fill: impl FnOnce(&Path) -> Result<()>,
    ) -> Result<()> {
        replace_dir(&self.weights_dir(name), fill)
    }
}

/// Replaces the folder `target` by what `fill` writes into a temporary folder beside it: the
/// temporary folder is renamed over the old one, so `target` is always whole (the old folder
/// or the new one).
pub fn replace_dir(target: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let parent = target.parent().unwrap_or(Path::new("."));
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = parent.join(format!(".{name}.{}.tmp", std::process::id()));
    if tmp.exists() {
        fs::remove_dir_all(&tmp).map_err(|e| TrainError::io(&tmp, e))?;
    }
    fill(&tmp)?;
    let old = parent.join(format!(".{name}.{}.old", std::process::id()));
    if target.exists() {
        fs::rename(target, &old).map_err(|e| TrainError::io(target, e))?;
    }
    fs::rename(&tmp, target).map_err(|e| TrainError::io(target, e))?;
    if old.exists() {
        fs::remove_dir_all(&old).map_err(|e| TrainError::io(&old, e))?;
    }
    Ok(())
}

/// Fails unless the config a run is resumed with (`asked`) is the one it was started with
/// (`saved`, read from `file`) but for the top-level `epochs`, naming the fields that differ.
pub fn check_resume_config<C: Serialize>(saved: &C, asked: &C, file: &Path) -> Result<()> {
    let without_epochs = |c: &C| {
        let mut v = serde_json::to_value(c).expect("configs serialise");
        if let Some(o) = v.as_object_mut() {
            o.remove("epochs");
        }
        v
    };
    let (a, b) = (without_epochs(saved), without_epochs(asked));
    if a == b {
        return Ok(());
    }
    let differ: Vec<String> = match (a.as_object(), b.as_object()) {
        (Some(a), Some(b)) => a
            .iter()
            .filter(|(k, v)| b.get(*k) != Some(*v))
            .map(|(k, _)| k.clone())
            .collect(),
        _ => vec!["(all)".into()],
    };
    Err(TrainError::Config {
        file: file.to_path_buf(),
        field: differ.join(", "),
        message: "differs from the config the run was started with; only `epochs` may change \
                  on --resume"
            .into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_are_whole_and_pruned() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::create(tmp.path(), &serde_json::json!({"a": 1})).unwrap();
        assert!(RunDir::create(tmp.path(), &serde_json::json!({"a": 2})).is_err());
        for epoch in 1..=4 {
            run.write_checkpoint(epoch, &serde_json::json!({"epoch": epoch}), |dir| {
                scenes::io::write_atomic(&dir.join("w.bin"), &[epoch as u8])?;
                Ok(())
            })
            .unwrap();
        }
        let list = run.list_checkpoints().unwrap();
        assert_eq!(list.iter().map(|(e, _)| *e).collect::<Vec<_>>(), vec![3, 4]);
        // A failed fill leaves the newest complete checkpoint as it was.
        let failed = run.write_checkpoint(5, &serde_json::json!({}), |_| {
            Err(TrainError::Invalid("disk full".into()))
        });
        assert!(failed.is_err());
        let (epoch, dir, state): (usize, PathBuf, serde_json::Value) =
            run.latest_checkpoint().unwrap().unwrap();
        assert_eq!(epoch, 4);
        assert_eq!(state["epoch"], 4);
        assert_eq!(fs::read(dir.join("w.bin")).unwrap(), vec![4]);
        let (_, config): (RunDir, serde_json::Value) = RunDir::open(tmp.path()).unwrap();
        assert_eq!(config["a"], 1);
    }

    #[test]
    fn a_resume_removes_what_a_killed_run_left_half_written() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::create(tmp.path(), &serde_json::json!({})).unwrap();
        run.write_checkpoint(1, &serde_json::json!({}), |_| Ok(()))
            .unwrap();
        let stale = [
            tmp.path().join(".best.4242.tmp"),
            tmp.path().join("checkpoints/.epoch-0002.4242.tmp"),
        ];
        for d in &stale {
            fs::create_dir_all(d).unwrap();
            fs::write(d.join("card.json"), b"{").unwrap();
        }
        let half_file = tmp.path().join(".metrics.jsonl.4242-0.tmp");
        fs::write(&half_file, b"{").unwrap();
        let kept = tmp.path().join(".keep");
        fs::write(&kept, b"").unwrap();
        RunDir::open::<serde_json::Value>(tmp.path()).unwrap();
        for p in stale.iter().chain([&half_file]) {
            assert!(!p.exists(), "{} is still there", p.display());
        }
        assert!(kept.exists() && tmp.path().join("checkpoints/epoch-0001").is_dir());
    }

    #[test]
    fn metrics_truncate_to_the_checkpoint() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::create(tmp.path(), &serde_json::json!({})).unwrap();
        for epoch in 1..=3 {
            run.log_metrics(&serde_json::json!({"epoch": epoch}))
                .unwrap();
        }
        run.truncate_metrics_after(2).unwrap();
        let text = fs::read_to_string(tmp.path().join(METRICS_FILE)).unwrap();
        assert_eq!(text, "{\"epoch\":1}\n{\"epoch\":2}\n");
    }

    #[test]
    fn weights_are_replaced_whole() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::create(tmp.path(), &serde_json::json!({})).unwrap();
        for v in [1u8, 2] {
            run.replace_weights("best", |dir| {
                scenes::io::write_atomic(&dir.join("card.json"), &[v])?;
                Ok(())
            })
            .unwrap();
        }
        assert_eq!(
            fs::read(tmp.path().join("best/card.json")).unwrap(),
            vec![2]
        );
        let leftovers = fs::read_dir(tmp.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with('.')
            })
            .count();
        assert_eq!(leftovers, 0);
    }
}
