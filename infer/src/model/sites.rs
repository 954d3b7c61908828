//! Where PAMs go: a list of insertion points, resolved into per-stage switches.

use serde::{Deserialize, Serialize};

use super::fusion::FusionPams;

/// An insertion point for a PAM, named after the DenseFusion stage whose (ReLU) output it
/// attends. Head sites put one module in each of the rotation, translation and confidence
/// heads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PamSite {
    /// The 128-channel concatenation of conv1 and e_conv1.
    Pointfeat1,
    /// The 256-channel concatenation of conv2 and e_conv2.
    Pointfeat2,
    /// The fused per-point feature after conv5 (512 channels), before conv6 and the pooling.
    Conv5,
    /// conv6's output (1024 channels), before the pooling.
    Conv6,
    /// After conv1_{r,t,c} (640 channels each).
    HeadConv1,
    /// After conv2_{r,t,c} (256 channels each).
    HeadConv2,
    /// After conv3_{r,t,c} (128 channels each).
    HeadConv3,
}

impl PamSite {
    /// The default placement ("Layout A", 10 modules): conv5 and every stage of the three heads.
    /// At r = 16 it gives the paper's 21.79 M parameters.
    pub fn layout_a() -> Vec<PamSite> {
        vec![
            PamSite::Conv5,
            PamSite::HeadConv1,
            PamSite::HeadConv2,
            PamSite::HeadConv3,
        ]
    }

    /// The refiner's default when PAMs are switched on there: its fused per-point feature.
    pub fn refiner_default() -> Vec<PamSite> {
        vec![PamSite::Conv5]
    }

    /// Whether the site exists in the refiner (its heads are global Linear layers).
    pub fn in_refiner(self) -> bool {
        !matches!(
            self,
            PamSite::HeadConv1 | PamSite::HeadConv2 | PamSite::HeadConv3
        )
    }

    /// The fusion-trunk switches for a list of sites.
    pub fn fusion(sites: &[PamSite]) -> FusionPams {
        FusionPams {
            pointfeat_1: sites.contains(&PamSite::Pointfeat1),
            pointfeat_2: sites.contains(&PamSite::Pointfeat2),
            conv5: sites.contains(&PamSite::Conv5),
            conv6: sites.contains(&PamSite::Conv6),
        }
    }

    /// The head switches (after conv1, conv2, conv3) for a list of sites.
    pub fn head(sites: &[PamSite]) -> [bool; 3] {
        [
            sites.contains(&PamSite::HeadConv1),
            sites.contains(&PamSite::HeadConv2),
            sites.contains(&PamSite::HeadConv3),
        ]
    }
}
