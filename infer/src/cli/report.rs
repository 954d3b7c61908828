//! `pam-infer report`: an evaluation as an HTML page (figures, accuracy-threshold curves,
//! error histograms, the worst estimates drawn over their frames).

use std::path::PathBuf;

use pam_infer::Result;
use pam_infer::eval_report::{EvalPageOptions, write_eval_page};

use super::eval::{ScoringArgs, score};

pub const EXAMPLES: &str = "Examples:
  # the quickstart's estimates; open report/eval/index.html in a browser
  pam-infer report --results quickstart/results.csv \\
                   --dataset quickstart/data/test/train_pbr --out report/eval
  # LineMod's test split, 16 worst estimates
  pam-infer report --results lm-results.csv --dataset /data/lm/test --out /tmp/lm-report \\
                   --worst 16";

#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    #[command(flatten)]
    pub scoring: ScoringArgs,
    /// Folder to write (index.html, curves.svg, errors.svg, worst/).
    #[arg(long)]
    pub out: PathBuf,
    /// Worst estimates drawn over their frames.
    #[arg(long, default_value_t = 8)]
    pub worst: usize,
}

pub fn run(args: ReportArgs) -> Result<()> {
    let (report, split, catalogue) = score(&args.scoring)?;
    let options = EvalPageOptions {
        title: format!(
            "Evaluation of {}",
            args.scoring.results.file_name().map_or_else(
                || args.scoring.results.display().to_string(),
                |n| n.to_string_lossy().into_owned()
            )
        ),
        worst: args.worst,
        ..Default::default()
    };
    let index = write_eval_page(&report, &split, &catalogue, &args.out, &options)?;
    println!(
        "report: ADD(-S) < 0.1 d {:.2} %, ADD-S AUC {:.2} % (mean over objects); open {}",
        report.mean.lm_accuracy_pct,
        report.mean.auc_adi_pct,
        index.display()
    );
    Ok(())
}
