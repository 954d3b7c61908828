//! `pam-train quickstart`: render, train, estimate, evaluate, draw and report, on built-in
//! defaults.

use std::path::PathBuf;

use pam_train::Result;
use pam_train::quickstart::{Quickstart, run_quickstart};

#[derive(clap::Args, Debug)]
pub struct QuickstartArgs {
    /// Where everything goes (data/, run/, seg/, results.csv, eval.md, overlays/, report/).
    #[arg(long, default_value = "quickstart")]
    pub out: PathBuf,
    /// Scenes rendered for training (5 views each).
    #[arg(long, default_value_t = 60)]
    pub train_scenes: u32,
    /// Scenes rendered for the test (5 views each).
    #[arg(long, default_value_t = 6)]
    pub test_scenes: u32,
    /// Training epochs.
    #[arg(long, default_value_t = 3)]
    pub epochs: usize,
    /// Training samples per epoch.
    #[arg(long, default_value_t = 700)]
    pub samples_per_epoch: usize,
    /// Segmentation epochs.
    #[arg(long, default_value_t = pam_train::quickstart::SEG_EPOCHS)]
    pub seg_epochs: usize,
    /// Segmentation training images per epoch.
    #[arg(long, default_value_t = pam_train::quickstart::SEG_SAMPLES_PER_EPOCH)]
    pub seg_samples_per_epoch: usize,
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

pub fn run(args: QuickstartArgs) -> Result<()> {
    let q = Quickstart {
        train_scenes: args.train_scenes,
        test_scenes: args.test_scenes,
        epochs: args.epochs,
        samples_per_epoch: args.samples_per_epoch,
        seg_epochs: args.seg_epochs,
        seg_samples_per_epoch: args.seg_samples_per_epoch,
        seed: args.seed,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        ..Quickstart::new(args.out)
    };
    let report = run_quickstart(&q)?;
    eprint!("{}", report.training.table());
    eprint!("{}", report.summary());
    Ok(())
}
