//! `pam-train presets`: a preset's full training config as JSON, to edit and pass back.

use pam_train::Result;
use pam_train::pose::{PRESETS, PoseTrainingConfig};

#[derive(clap::Args, Debug)]
pub struct PresetsArgs {
    /// linemod, ycb or quick.
    #[arg(long, default_value = "quick")]
    pub preset: String,
    /// Object classes the heads predict.
    #[arg(long, default_value_t = 3)]
    pub objects: usize,
}

pub fn run(args: PresetsArgs) -> Result<()> {
    let config = PoseTrainingConfig::preset(&args.preset, args.objects).ok_or_else(|| {
        pam_train::TrainError::Invalid(format!(
            "--preset {}: expected one of {}",
            args.preset,
            PRESETS.join(", ")
        ))
    })?;
    println!(
        "{}",
        serde_json::to_string_pretty(&config).expect("configs serialise")
    );
    Ok(())
}
