//! `pam-infer params`: parameter counts beside the PAM paper's Table I.

use burn::prelude::*;
use serde::Serialize;

use crate::model::{PamConfig, PamSite, PoseNetConfig};
use crate::weights::named::trainable_params;

/// The paper's Table I (LineMod PoseNet, millions): base and r = 4, 8, 16, 32, 64.
pub const PAPER_TABLE_I: [(Option<usize>, f64); 6] = [
    (None, 21.44),
    (Some(4), 23.01),
    (Some(8), 22.17),
    (Some(16), 21.79),
    (Some(32), 21.62),
    (Some(64), 21.53),
];

/// One row: the base network (`reduction` None) or PAM at a reduction ratio.
#[derive(Debug, Clone, Serialize)]
pub struct ParamsRow {
    pub reduction: Option<usize>,
    pub params: usize,
    pub paper_millions: f64,
}

/// Counts the LineMod-sized (K = 13) estimator for each row of Table I, PAMs at `sites`.
pub fn table(sites: &[PamSite], device: &Device) -> Vec<ParamsRow> {
    PAPER_TABLE_I
        .iter()
        .map(|&(reduction, paper_millions)| {
            let config = match reduction {
                None => PoseNetConfig::densefusion(500, 13),
                Some(r) => PoseNetConfig::new(500, 13)
                    .with_pam(PamConfig::new().with_reduction(r))
                    .with_sites(sites.to_vec()),
            };
            ParamsRow {
                reduction,
                params: trainable_params(&config.init(device)),
                paper_millions,
            }
        })
        .collect()
}

/// The rows as a Markdown table.
pub fn to_markdown(rows: &[ParamsRow], sites: &[PamSite]) -> String {
    let mut s = format!(
        "LineMod PoseNet (K = 13, without the refiner), PAM sites {sites:?}\n\n\
         | network | parameters | millions | paper (Table I) |\n|---|---|---|---|\n"
    );
    for row in rows {
        let name = match row.reduction {
            None => "base (DenseFusion)".to_string(),
            Some(r) => format!("PAM r = {r}"),
        };
        s += &format!(
            "| {name} | {} | {:.2} M | {:.2} M |\n",
            row.params,
            row.params as f64 / 1e6,
            row.paper_millions
        );
    }
    s
}
