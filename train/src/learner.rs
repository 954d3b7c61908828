//! The one training loop every task runs through: epochs over a run folder, the progress bar,
//! the weights folders, the metrics lines and the checkpoints, in an order that a kill at any
//! moment cannot break. A task ([`Task`]) says what an epoch trains, how it is validated, what
//! "better" means and what its metrics line holds; the pose estimator and refiner, the
//! segmentation network and the point-cloud classifiers are its uses, as burn's `Learner`
//! serves burn's examples.
//!
//! Not for: opening or creating the run folder (each task's config decides what a resume may
//! change), nor what happens inside an epoch.
//!
//! Per epoch: train, validate, check, decide "better", build the metrics line, then write the
//! weights folders, append the line, redraw `curves.svg`, and write the checkpoint last. A run killed before the
//! checkpoint redoes the epoch from the previous one (identically: tasks draw every random
//! choice from streams keyed by the epoch) and rewrites what the first try wrote.

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::ProgressBar;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::run_dir::RunDir;

/// The weights folder of the best epoch so far.
pub const BEST_DIR: &str = "best";

/// A checkpoint's `state.json`: the epoch it was written after and the task's own record,
/// whose fields sit beside `epoch` at the top level.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Checkpoint<S> {
    /// The last epoch done.
    pub epoch: usize,
    #[serde(flatten)]
    pub task: S,
}

/// How long an epoch took.
#[derive(Debug, Clone, Copy)]
pub struct EpochTiming {
    /// Training alone.
    pub train_seconds: f64,
    /// Training and validation.
    pub seconds: f64,
}

/// One task the loop trains.
pub trait Task {
    /// What a checkpoint records besides the epoch and the tensors.
    type State: Serialize;
    /// An epoch's training figures.
    type Trained;
    /// An epoch's validation figures.
    type Validated;
    /// The epoch's line in `metrics.jsonl`.
    type Metrics: Serialize;

    /// The progress bar's label for `epoch`.
    fn label(&self, epoch: usize) -> String;
    /// The progress bar's length for `epoch`, in the units [`Task::train_epoch`] counts.
    fn epoch_len(&self, epoch: usize) -> u64;
    /// Trains epoch `epoch`, advancing `bar`.
    fn train_epoch(&mut self, epoch: usize, bar: &ProgressBar) -> Result<Self::Trained>;
    /// Scores the network after epoch `epoch` on the task's held-out data.
    fn validate(&mut self, epoch: usize, bar: &ProgressBar) -> Result<Self::Validated>;
    /// Fails when the epoch is unusable (e.g. a diverged loss), before anything is written:
    /// the previous checkpoint stays the one to resume from.
    fn check(&self, _epoch: usize, _trained: &Self::Trained, _val: &Self::Validated) -> Result<()> {
        Ok(())
    }
    /// Whether the epoch is better than every earlier one; the task may act on the
    /// validation here (a schedule's decay).
    fn improved(&mut self, epoch: usize, val: &Self::Validated) -> bool;
    /// The epoch's metrics line.
    fn metrics(
        &self,
        epoch: usize,
        trained: &Self::Trained,
        val: &Self::Validated,
        best: bool,
        timing: EpochTiming,
    ) -> Self::Metrics;
    /// Writes the current networks as a weights folder into `dir` (an empty folder).
    fn export(&self, dir: &Path, metrics: &Self::Metrics) -> Result<()>;
    /// Weights folders rewritten after every epoch besides [`BEST_DIR`] (e.g. `last`).
    fn exported_every_epoch(&self) -> &'static [&'static str] {
        &[]
    }
    /// Takes the finished epoch into the task's record (after its line is written).
    fn record(&mut self, _epoch: usize, _metrics: &Self::Metrics, _best: bool) {}
    /// The record the next checkpoint holds.
    fn state(&self) -> Self::State;
    /// Writes the tensors of a checkpoint (networks, optimiser) into `dir`.
    fn save(&self, dir: &Path) -> Result<()>;
}

/// The newest complete checkpoint of `run`, with its folder and its task record; the metrics
/// lines of later epochs (written by a process killed before their checkpoint) are dropped.
pub fn resume_point<S: DeserializeOwned>(run: &RunDir) -> Result<Option<(usize, PathBuf, S)>> {
    let Some((epoch, dir, state)) = run.latest_checkpoint::<Checkpoint<S>>()? else {
        return Ok(None);
    };
    run.truncate_metrics_after(epoch)?;
    Ok(Some((epoch, dir, state.task)))
}

/// The run folder a task trains in, with where it continues: a new folder in `out` (epoch 1),
/// or with `resume` the run there, whose config must be `config` but for `epochs`
/// ([`RunDir::resume_with`], `upgrade` filling the fields an older `config.json` lacks), and
/// its newest checkpoint when it has one.
#[allow(clippy::type_complexity)]
pub fn open_run<C: Serialize + DeserializeOwned, S: DeserializeOwned>(
    out: &Path,
    config: &C,
    resume: bool,
    upgrade: impl FnOnce(&mut serde_json::Value),
) -> Result<(RunDir, Option<(usize, PathBuf, S)>)> {
    if !resume {
        return Ok((RunDir::create(out, config)?, None));
    }
    let run = RunDir::resume_with(out, config, upgrade)?;
    let point = resume_point(&run)?;
    Ok((run, point))
}

/// Fails unless the `field` a checkpoint in `dir` recorded equals what the resumed run is
/// asked to train on (a run's objects or classes cannot change).
pub fn check_recorded<T: PartialEq + std::fmt::Debug>(
    dir: &Path,
    field: &str,
    recorded: &T,
    asked: &T,
) -> Result<()> {
    if recorded == asked {
        return Ok(());
    }
    Err(crate::error::TrainError::Config {
        file: dir.join(crate::run_dir::STATE_FILE),
        field: field.into(),
        message: format!("the run trains {recorded:?}; asked to resume it with {asked:?}"),
    })
}

/// Trains epochs `first..=last` of `task` in `run`; returns their metrics lines.
pub fn fit<T: Task>(
    task: &mut T,
    run: &RunDir,
    first: usize,
    last: usize,
    progress: bool,
) -> Result<Vec<T::Metrics>> {
    let mut lines = Vec::new();
    for epoch in first..=last {
        let started = Instant::now();
        let bar = crate::progress::bar(task.epoch_len(epoch), progress, &task.label(epoch));
        let trained = task.train_epoch(epoch, &bar)?;
        let train_seconds = started.elapsed().as_secs_f64();
        bar.set_message("validating");
        let val = task.validate(epoch, &bar)?;
        bar.finish_and_clear();
        task.check(epoch, &trained, &val)?;
        let best = task.improved(epoch, &val);
        let timing = EpochTiming {
            train_seconds,
            seconds: started.elapsed().as_secs_f64(),
        };
        let metrics = task.metrics(epoch, &trained, &val, best, timing);
        if best {
            run.replace_weights(BEST_DIR, |dir| task.export(dir, &metrics))?;
        }
        for name in task.exported_every_epoch() {
            run.replace_weights(name, |dir| task.export(dir, &metrics))?;
        }
        run.log_metrics(&metrics)?;
        crate::curves::write_curves(run.root())?;
        task.record(epoch, &metrics, best);
        let checkpoint = Checkpoint {
            epoch,
            task: task.state(),
        };
        run.write_checkpoint(epoch, &checkpoint, |dir| task.save(dir))?;
        lines.push(metrics);
    }
    Ok(lines)
}

/// Epochs a run's summary table shows besides the improving ones (a 600-epoch run would not
/// fit a terminal).
pub const LAST_ROWS: usize = 10;

/// The rows of a run's summary table: every epoch that was the best so far when it ended, and
/// the last [`LAST_ROWS`].
pub fn table_rows<M>(epochs: &[M], best: impl Fn(&M) -> bool) -> impl Iterator<Item = &M> {
    let n = epochs.len();
    epochs
        .iter()
        .enumerate()
        .filter(move |(i, m)| best(m) || i + LAST_ROWS >= n)
        .map(|(_, m)| m)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A task whose "network" is a counter: enough to see the loop's files and order.
    struct Counter {
        value: u64,
        best: Option<u64>,
        fail_at: Option<usize>,
    }

    #[derive(Serialize, Deserialize, PartialEq, Debug)]
    struct CounterState {
        value: u64,
        best: Option<u64>,
    }

    impl Task for Counter {
        type State = CounterState;
        type Trained = u64;
        type Validated = u64;
        type Metrics = serde_json::Value;
        fn label(&self, epoch: usize) -> String {
            format!("epoch {epoch}")
        }
        fn epoch_len(&self, _: usize) -> u64 {
            1
        }
        fn train_epoch(&mut self, epoch: usize, bar: &ProgressBar) -> Result<u64> {
            self.value += epoch as u64;
            bar.inc(1);
            Ok(self.value)
        }
        fn validate(&mut self, _: usize, _: &ProgressBar) -> Result<u64> {
            // Better (lower) on odd values only.
            Ok(if self.value % 2 == 1 { 0 } else { 100 } + self.value)
        }
        fn check(&self, epoch: usize, _: &u64, _: &u64) -> Result<()> {
            match self.fail_at {
                Some(e) if e == epoch => Err(crate::error::TrainError::Invalid("diverged".into())),
                _ => Ok(()),
            }
        }
        fn improved(&mut self, _: usize, val: &u64) -> bool {
            let better = self.best.is_none_or(|b| *val < b);
            if better {
                self.best = Some(*val);
            }
            better
        }
        fn metrics(
            &self,
            epoch: usize,
            t: &u64,
            v: &u64,
            best: bool,
            _: EpochTiming,
        ) -> Self::Metrics {
            serde_json::json!({"epoch": epoch, "trained": t, "val": v, "best": best})
        }
        fn export(&self, dir: &Path, m: &Self::Metrics) -> Result<()> {
            std::fs::create_dir_all(dir).unwrap();
            std::fs::write(dir.join("value"), m["trained"].to_string()).unwrap();
            Ok(())
        }
        fn exported_every_epoch(&self) -> &'static [&'static str] {
            &["last"]
        }
        fn state(&self) -> CounterState {
            CounterState {
                value: self.value,
                best: self.best,
            }
        }
        fn save(&self, dir: &Path) -> Result<()> {
            std::fs::write(dir.join("net"), self.value.to_string()).unwrap();
            Ok(())
        }
    }

    fn read(path: PathBuf) -> String {
        std::fs::read_to_string(path).unwrap()
    }

    #[test]
    fn epochs_write_best_last_metrics_and_a_checkpoint_that_resumes_the_same() {
        let tmp = tempfile::tempdir().unwrap();
        let whole = tmp.path().join("whole");
        let run = RunDir::create(&whole, &serde_json::json!({})).unwrap();
        let mut task = Counter {
            value: 0,
            best: None,
            fail_at: None,
        };
        let lines = fit(&mut task, &run, 1, 4, false).unwrap();
        // values 1, 3, 6, 10: validated 1, 3, 106, 110; 1 is the best.
        let best: Vec<bool> = lines.iter().map(|l| l["best"].as_bool().unwrap()).collect();
        assert_eq!(best, [true, false, false, false]);
        assert_eq!(read(whole.join("best/value")), "1");
        assert_eq!(read(whole.join("last/value")), "10");
        assert_eq!(read(whole.join("metrics.jsonl")).lines().count(), 4);
        let state: Checkpoint<CounterState> = serde_json::from_str(&read(
            whole
                .join("checkpoints/epoch-0004")
                .join(crate::run_dir::STATE_FILE),
        ))
        .unwrap();
        assert_eq!(state.epoch, 4);
        assert_eq!(state.task.value, 10);

        // Two epochs, a resume from the checkpoint, two more: the same files.
        let split = tmp.path().join("split");
        let run = RunDir::create(&split, &serde_json::json!({})).unwrap();
        let mut first = Counter {
            value: 0,
            best: None,
            fail_at: None,
        };
        fit(&mut first, &run, 1, 2, false).unwrap();
        let (epoch, _, s): (usize, PathBuf, CounterState) = resume_point(&run).unwrap().unwrap();
        let mut again = Counter {
            value: s.value,
            best: s.best,
            fail_at: None,
        };
        fit(&mut again, &run, epoch + 1, 4, false).unwrap();
        for file in ["metrics.jsonl", "best/value", "last/value"] {
            assert_eq!(read(whole.join(file)), read(split.join(file)), "{file}");
        }
    }

    #[test]
    fn a_table_shows_the_improving_epochs_and_the_last_ten() {
        // (epoch, best): epochs 1 and 3 improved, 25 epochs in all.
        let epochs: Vec<(usize, bool)> = (1..=25).map(|e| (e, e == 1 || e == 3)).collect();
        let shown: Vec<usize> = table_rows(&epochs, |m| m.1).map(|m| m.0).collect();
        let mut expected = vec![1, 3];
        expected.extend(16..=25);
        assert_eq!(shown, expected);
        let short: Vec<usize> = table_rows(&epochs[..4], |m| m.1).map(|m| m.0).collect();
        assert_eq!(short, [1, 2, 3, 4]);
    }

    #[test]
    fn a_failed_check_writes_nothing_for_that_epoch() {
        let tmp = tempfile::tempdir().unwrap();
        let run = RunDir::create(tmp.path(), &serde_json::json!({})).unwrap();
        let mut task = Counter {
            value: 0,
            best: None,
            fail_at: Some(2),
        };
        assert!(fit(&mut task, &run, 1, 3, false).is_err());
        assert_eq!(read(tmp.path().join("metrics.jsonl")).lines().count(), 1);
        assert_eq!(read(tmp.path().join("last/value")), "1");
        let (epoch, _, _): (usize, PathBuf, CounterState) = resume_point(&run).unwrap().unwrap();
        assert_eq!(epoch, 1);
    }
}
