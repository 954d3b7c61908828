//! `pam-infer params`.

use clap::Args;
use pam_infer::model::PamSite;

#[derive(Args, Debug)]
pub struct ParamsArgs {
    /// PAM sites (default: Layout A = conv5 head-conv1 head-conv2 head-conv3).
    #[arg(long, value_delimiter = ',', value_parser = parse_site)]
    sites: Option<Vec<PamSite>>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

fn parse_site(s: &str) -> Result<PamSite, String> {
    serde_json::from_value(serde_json::Value::String(s.replace('-', "_"))).map_err(|_| {
        format!(
            "unknown PAM site `{s}`: expected pointfeat1, pointfeat2, conv5, conv6, head-conv1, \
             head-conv2, head-conv3"
        )
    })
}

pub fn run(args: ParamsArgs) -> pam_infer::Result<()> {
    let sites = args.sites.unwrap_or_else(PamSite::layout_a);
    let device = pam_infer::backend::device(None)?;
    let rows = pam_infer::params::table(&sites, &device);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).expect("rows serialise")
        );
    } else {
        print!("{}", pam_infer::params::to_markdown(&rows, &sites));
    }
    Ok(())
}
