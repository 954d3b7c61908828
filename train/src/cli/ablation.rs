//! `pam-train ablation`: Table II (base, CAP, GAP, CAP + GAP at r = 16) and the reduction
//! sweep (r = 4 ... 64) on one dataset, into one table.

use pam_train::Result;
use pam_train::ablation::{run_ablation, table, table_ii_variants};

use super::pose::{PoseArgs, prepare};

#[derive(clap::Args, Debug)]
pub struct AblationArgs {
    /// The same options as `pam-train pose`; --out is the ablation folder (one run per
    /// variant inside, resumed when present), --no-pam, --paths and --reduction are set per
    /// variant.
    #[command(flatten)]
    pub pose: PoseArgs,
    /// Only Table II's four rows, without the reduction sweep.
    #[arg(long)]
    pub table_ii_only: bool,
}

pub fn run(args: AblationArgs) -> Result<()> {
    let p = prepare(&args.pose)?;
    let mut variants = table_ii_variants();
    if args.table_ii_only {
        variants.truncate(4);
    }
    let device = pam_infer::backend::device(args.pose.run.device.as_deref())?.autodiff();
    let progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let results = run_ablation(
        &p.config,
        &variants,
        &p.data(),
        &args.pose.run.out,
        device,
        progress,
    )?;
    print!("{}", table(&results));
    eprintln!(
        "table in {}",
        args.pose.run.out.join("ablation.md").display()
    );
    Ok(())
}
