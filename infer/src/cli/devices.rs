//! `pam-infer devices`: the backends of this build, and the adapter a wgpu name runs on.

use clap::Args;

#[derive(Args, Debug)]
pub struct DevicesArgs {
    /// A backend name to resolve (`wgpu`, `wgpu:0`, `wgpu:cpu`, ...): prints the adapter it
    /// runs on, or fails with one line saying why there is none.
    #[arg(long)]
    backend: Option<String>,
}

pub fn run(args: DevicesArgs) -> pam_infer::Result<()> {
    match args.backend {
        Some(name) => println!("{name}: {}", pam_infer::backend::describe(&name)?),
        None => println!(
            "backends in this build: {}",
            pam_infer::backend::available().join(", ")
        ),
    }
    Ok(())
}
