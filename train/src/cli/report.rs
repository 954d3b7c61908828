//! `pam-train report`: a training run as an HTML page (its curves, every epoch, its config).

use std::path::PathBuf;

use pam_train::Result;

pub const EXAMPLES: &str = "Examples:
  # the quickstart's run; open report/run/index.html in a browser
  pam-train report quickstart/run --out report/run
  # a segmentation run
  pam-train report runs/seg --out /tmp/seg-report";

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// A run folder of `pam-train pose`, `seg` or `classify` (config.json, metrics.jsonl).
    pub run: PathBuf,
    /// Folder to write (index.html, curves.svg).
    #[arg(long)]
    pub out: PathBuf,
}

pub fn run(args: ReportArgs) -> Result<()> {
    let index = pam_train::curves::write_report(&args.run, &args.out)?;
    println!("report: open {}", index.display());
    Ok(())
}
