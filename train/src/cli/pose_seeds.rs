//! `pam-train pose --seeds A,B,...`: the same run once per seed, side by side, one
//! `pam-train pose` process each with an equal share of the threads, into `OUT/seed-S/`; when
//! all have finished, the best weights of the seed with the lowest validation distance are
//! copied to `OUT/best/` (`pam_train::pose::best_seed`).
//!
//! Separate processes because burn's flex backend computes on one global thread pool and
//! draws from one global generator: two runs in one process would share both.

use std::ffi::OsString;
use std::fs;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use pam_train::pose::best_seed::{SeedResult, install_choice, seed_dir, seed_result};
use pam_train::run_dir::CONFIG_FILE;
use pam_train::{Result, TrainError};

use super::pose::PoseArgs;

/// The log of a seed's process, in its run folder.
const LOG_FILE: &str = "train.log";

/// The options `--seeds` sets per process; everything else is passed on as given.
const PER_SEED_VALUES: [&str; 3] = ["--seeds", "--out", "--seed"];
const PER_SEED_FLAGS: [&str; 1] = ["--resume"];

/// The command line after `pam-train pose` without the per-seed options.
fn shared_args(args: impl IntoIterator<Item = OsString>) -> Vec<OsString> {
    let mut out = Vec::new();
    let mut skip_value = false;
    for arg in args {
        if std::mem::take(&mut skip_value) {
            continue;
        }
        let text = arg.to_string_lossy();
        let name = text.split('=').next().unwrap_or_default();
        if PER_SEED_VALUES.contains(&name) {
            skip_value = !text.contains('=');
        } else if !PER_SEED_FLAGS.contains(&name) {
            out.push(arg);
        }
    }
    out
}

/// Threads for each of `runs` processes: `RAYON_NUM_THREADS` (else the machine's cores)
/// shared out, at least one each.
fn threads_per_run(runs: usize, rayon_num_threads: Option<&str>) -> usize {
    let total = rayon_num_threads
        .and_then(|v| v.parse::<usize>().ok())
        .filter(|&n| n > 0)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    (total / runs).max(1)
}

/// Whether `seed` continues a run in its folder; an error when the folder holds one and
/// `--resume` was not given.
fn continues(args: &PoseArgs, seed: u64) -> Result<bool> {
    let config = seed_dir(&args.run.out, seed).join(CONFIG_FILE);
    if config.exists() && !args.run.resume {
        return Err(TrainError::Config {
            file: config,
            field: "run folder".into(),
            message: "already holds a run; pass --resume to continue the seeds' runs, or \
                      choose another --out"
                .into(),
        });
    }
    Ok(config.exists())
}

/// Starts one process for `seed` with its output in its run folder's log.
fn spawn(
    args: &PoseArgs,
    shared: &[OsString],
    seed: u64,
    resume: bool,
    threads: usize,
) -> Result<Child> {
    let dir = seed_dir(&args.run.out, seed);
    fs::create_dir_all(&dir).map_err(|e| TrainError::io(&dir, e))?;
    let log_path = dir.join(LOG_FILE);
    let log = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(&log_path)
        .map_err(|e| TrainError::io(&log_path, e))?;
    let err_log = log.try_clone().map_err(|e| TrainError::io(&log_path, e))?;
    let exe = std::env::current_exe().map_err(|e| TrainError::io(Path::new("pam-train"), e))?;
    let mut command = Command::new(exe);
    command
        .arg("pose")
        .args(shared)
        .arg("--out")
        .arg(&dir)
        .arg("--seed")
        .arg(seed.to_string())
        .env("RAYON_NUM_THREADS", threads.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err_log);
    if resume {
        command.arg("--resume");
    }
    command.spawn().map_err(|e| TrainError::io(&dir, e))
}

fn progress_line(seed: u64, result: &Option<SeedResult>) -> String {
    match result {
        None => format!("seed {seed}: first epoch"),
        Some(r) => format!(
            "seed {seed}: {} epoch(s) done, best {:.1} mm ({:.1}% < 0.1 d) at epoch {}",
            r.epochs,
            r.val_distance_m * 1000.0,
            r.val_pass_rate * 100.0,
            r.best_epoch
        ),
    }
}

pub fn run(args: &PoseArgs) -> Result<()> {
    let seeds = args.seeds.clone();
    let mut distinct = seeds.clone();
    distinct.sort_unstable();
    distinct.dedup();
    if distinct.len() != seeds.len() {
        return Err(TrainError::Invalid(format!(
            "--seeds {seeds:?}: expected different seeds"
        )));
    }
    let shared = shared_args(std::env::args_os().skip(2));
    let threads = threads_per_run(
        seeds.len(),
        std::env::var("RAYON_NUM_THREADS").ok().as_deref(),
    );
    eprintln!(
        "training seeds {seeds:?} side by side, {threads} thread(s) each, into {}/seed-*/ \
         (logs: train.log there)",
        args.run.out.display()
    );
    // Every folder is checked before any process starts, so a refusal leaves nothing running.
    let resume = seeds
        .iter()
        .map(|&seed| continues(args, seed))
        .collect::<Result<Vec<bool>>>()?;
    let mut children: Vec<(u64, Child)> = Vec::new();
    for (&seed, &resume) in seeds.iter().zip(&resume) {
        match spawn(args, &shared, seed, resume, threads) {
            Ok(child) => children.push((seed, child)),
            Err(e) => {
                for (_, mut child) in children {
                    let _ = child.kill();
                    let _ = child.wait();
                }
                return Err(e);
            }
        }
    }

    let show = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let bars = MultiProgress::new();
    let style = ProgressStyle::with_template("{spinner} {msg} [{elapsed_precise}]")
        .expect("a valid template");
    let bars: Vec<ProgressBar> = seeds
        .iter()
        .map(|_| {
            let bar = if show {
                bars.add(ProgressBar::new_spinner())
            } else {
                ProgressBar::hidden()
            };
            bar.set_style(style.clone());
            bar
        })
        .collect();
    let mut logged = vec![0usize; seeds.len()];
    let mut failed = Vec::new();
    while !children.is_empty() {
        std::thread::sleep(Duration::from_millis(if show { 500 } else { 5000 }));
        for (i, &seed) in seeds.iter().enumerate() {
            let result = seed_result(&seed_dir(&args.run.out, seed), seed)
                .ok()
                .flatten();
            let epochs = result.as_ref().map_or(0, |r| r.epochs);
            let line = progress_line(seed, &result);
            if epochs > logged[i] {
                logged[i] = epochs;
                tracing::info!("{line}");
            }
            bars[i].set_message(line);
            bars[i].tick();
        }
        let mut running = Vec::new();
        for (seed, mut child) in children {
            match child
                .try_wait()
                .map_err(|e| TrainError::io(&seed_dir(&args.run.out, seed), e))?
            {
                None => running.push((seed, child)),
                Some(status) if status.success() => {}
                Some(status) => {
                    let log = seed_dir(&args.run.out, seed).join(LOG_FILE);
                    let last = fs::read_to_string(&log).unwrap_or_default();
                    let last = last.lines().rev().find(|l| !l.trim().is_empty());
                    failed.push(format!(
                        "seed {seed} ({status}: {}; log {})",
                        last.unwrap_or("no output").trim(),
                        log.display()
                    ))
                }
            }
        }
        children = running;
    }
    bars.iter().for_each(ProgressBar::finish_and_clear);
    if !failed.is_empty() {
        let kept = if failed.len() < seeds.len() {
            "; the other seeds' runs are complete and kept"
        } else {
            ""
        };
        return Err(TrainError::Invalid(format!(
            "training failed for {}{kept}",
            failed.join(", ")
        )));
    }
    let mut results = Vec::new();
    for &seed in &seeds {
        results.push(
            seed_result(&seed_dir(&args.run.out, seed), seed)?.ok_or_else(|| {
                TrainError::Invalid(format!("seed {seed}: finished without a validated epoch"))
            })?,
        );
    }
    let summary = install_choice(&args.run.out, results)?;
    eprint!("{}", summary.table());
    eprintln!(
        "seed {} validates best; its weights are in {}",
        summary.chosen_seed,
        args.run.out.join("best").display()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(args: &[&str]) -> Vec<OsString> {
        args.iter().map(OsString::from).collect()
    }

    #[test]
    fn per_seed_options_are_dropped_and_the_rest_kept_in_order() {
        let given = strings(&[
            "--data",
            "d",
            "--seeds",
            "0,1",
            "--out",
            "runs/x",
            "--render-seed",
            "5",
            "--seed=3",
            "--resume",
            "--seeds=4",
            "--epochs",
            "2",
        ]);
        let kept = strings(&["--data", "d", "--render-seed", "5", "--epochs", "2"]);
        assert_eq!(shared_args(given), kept);
    }

    #[test]
    fn threads_are_shared_out_at_least_one_each() {
        assert_eq!(threads_per_run(2, Some("4")), 2);
        assert_eq!(threads_per_run(3, Some("4")), 1);
        assert_eq!(threads_per_run(8, Some("4")), 1);
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        assert_eq!(threads_per_run(1, None), cores);
        assert_eq!(threads_per_run(1, Some("0")), cores);
    }
}
