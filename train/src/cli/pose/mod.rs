//! `pam-train pose`: trains the estimator (and the refiner) on a BOP split, a real dataset in
//! its own layout (YCB-Video, Linemod_preprocessed) or frames rendered while training,
//! validating after every epoch, into a run folder whose `best/` is a pam-infer weights folder.
//!
//! - `args`: the command line ([`PoseArgs`], [`DataFormat`]).
//! - `models`: the models trained on ([`load_models`]).
//! - `sources`: the training and validation frames ([`open_file_source`]).
//! - `config`: the training config of a new run.
//! - `prepare`: the loaders and objects of a run ([`prepare`]).
//! - [`run`] (here): one training run.

mod args;
mod config;
mod models;
mod prepare;
mod sources;

pub use args::{DataFormat, PoseArgs};
pub use models::load_models;
pub use prepare::prepare;
pub use sources::{FileSource, open_file_source};

use pam_train::Result;
use pam_train::pose::run_pose_training;

/// One run (`--seeds` runs go through `pose_seeds`, which starts one of these per seed).
pub fn run(args: PoseArgs) -> Result<()> {
    // Bad device names fail before the data is indexed.
    let devices: Vec<_> = match &args.devices {
        Some(list) => pam_infer::backend::devices(list)?,
        None => vec![pam_infer::backend::device(args.run.device.as_deref())?],
    }
    .into_iter()
    .map(|d| d.autodiff())
    .collect();
    let p = prepare(&args)?;
    eprintln!(
        "training {} objects on {} items ({} validation) with the {} config into {}",
        p.table.len(),
        p.train.len(),
        p.val.len(),
        p.config.preset,
        args.run.out.display()
    );
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let summary = run_pose_training(
        p.config.clone(),
        &p.data(),
        &args.run.out,
        args.run.resume,
        devices,
        progress,
    )?;
    eprint!("{}", summary.table());
    match (summary.best_distance_m, summary.best_pass_rate) {
        (Some(d), Some(p)) => eprintln!(
            "best validation: {:.1} mm mean distance, {:.1}% under 0.1 x diameter; weights in {}",
            d * 1000.0,
            p * 100.0,
            summary.weights_dir.display()
        ),
        _ => eprintln!("no validation result yet"),
    }
    Ok(())
}
