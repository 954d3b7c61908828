//! The estimator (DenseFusion's `PoseNet`): colour encoder, dense fusion and three per-point
//! heads predicting, for every sampled point, an unnormalised quaternion, a translation offset
//! (metres; the point's hypothesis is `p_i + t_i`) and a confidence.

use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};

use super::fusion::{FusionConfig, PoseNetFeat};
use super::layers::{Pointwise, PointwiseConfig, select_object};
use super::pam::{Pam, PamConfig, PamPaths};
use super::psp::{EncoderConfig, PspNet};
use super::sites::PamSite;

/// The estimator's configuration. `PoseNetConfig::new(num_points, num_objects)` is PAM with
/// r = 16 in Layout A on DenseFusion's widths; [`PoseNetConfig::densefusion`] is the base.
#[derive(Config, Debug, PartialEq)]
pub struct PoseNetConfig {
    /// Points sampled per object (DenseFusion: 500 for LineMod, 1000 for YCB-Video).
    pub num_points: usize,
    /// Object classes K the heads predict for.
    pub num_objects: usize,
    #[config(default = "EncoderConfig::new()")]
    pub encoder: EncoderConfig,
    #[config(default = "FusionConfig::new()")]
    pub fusion: FusionConfig,
    /// Widths of conv1, conv2, conv3 in each head.
    #[config(default = "[640, 256, 128]")]
    pub head: [usize; 3],
    #[config(default = "PamConfig::new()")]
    pub pam: PamConfig,
    /// Where the PAMs go.
    #[config(default = "PamSite::layout_a()")]
    pub sites: Vec<PamSite>,
    /// Scale applied to the DenseFusion crop before the colour encoder (1.0: none). Crops are
    /// multiples of 40 pixels and the encoder needs multiples of 8, so this must be a multiple
    /// of 0.2. The point sampling stays at full resolution; each point reads the embedding of
    /// the scaled pixel it falls in.
    #[config(default = 1.0)]
    pub crop_scale: f64,
    /// Feed the point branch the cloud minus its centroid (the hypotheses stay `p_i + t_i` in
    /// the camera frame). DenseFusion feeds the raw camera-frame cloud (`false`); centring
    /// makes the features independent of where the object stands, which the short CPU runs
    /// need (docs/train.md).
    #[config(default = false)]
    pub centre_points: bool,
    /// Factor on the point branch's input coordinates (1.0: metres, as DenseFusion). A cloud
    /// 0.1 m across gives the first layer inputs ten times smaller than the colour
    /// embedding's; a larger factor lets a short run use the geometry without waiting for
    /// Adam to grow the first layer's weights.
    #[config(default = 1.0)]
    pub point_input_scale: f64,
    /// The translation head predicts each hypothesis relative to the cloud's centroid `p̄`
    /// instead of to its own point: `t_i = head_i - (p_i - p̄)`, so `p_i + t_i = p̄ + head_i`.
    /// DenseFusion's `false` makes the head learn to cancel `p_i` through its ReLU layers
    /// before it can place the object, which a short run does not have time for.
    #[config(default = false)]
    pub offsets_from_centroid: bool,
}

impl PoseNetConfig {
    /// DenseFusion's PoseNet, no attention.
    pub fn densefusion(num_points: usize, num_objects: usize) -> Self {
        PoseNetConfig::new(num_points, num_objects).with_sites(Vec::new())
    }

    /// The CPU-sized network: the same PAM structure (Layout A, r = 16) on a half-width encoder
    /// and fusion trunk, quarter-width heads and a 0.4x crop (120x160 -> 48x64), for users
    /// without a GPU and for quick training runs.
    pub fn cpu(num_points: usize, num_objects: usize) -> Self {
        PoseNetConfig::new(num_points, num_objects)
            .with_encoder(
                EncoderConfig::new()
                    .with_width(32)
                    .with_psp_out(256)
                    .with_up([64, 32, 32])
                    .with_unused_classifier(false),
            )
            .with_fusion(
                FusionConfig::new()
                    .with_c1(32)
                    .with_c2(64)
                    .with_c5(256)
                    .with_c6(512),
            )
            .with_head([160, 64, 32])
            .with_crop_scale(0.4)
    }

    /// Fields added after weights folders were first written, with their defaults filled into
    /// an older card's config (`scenes::io::fill_missing`): such cards mean DenseFusion's input.
    pub const ADDED_FIELDS: [&'static str; 3] = [
        "centre_points",
        "point_input_scale",
        "offsets_from_centroid",
    ];

    /// Gives a serialised config written before [`Self::ADDED_FIELDS`] existed their defaults.
    pub fn upgrade_json(config: &mut serde_json::Value) {
        let defaults = serde_json::to_value(PoseNetConfig::new(1, 1)).expect("config serialises");
        scenes::io::fill_missing(config, &defaults, &Self::ADDED_FIELDS);
    }

    /// Checks what the types cannot: the crop scale and the PAM reduction.
    pub fn validate(&self) -> Result<(), String> {
        let steps = self.crop_scale / 0.2;
        if !(self.crop_scale > 0.0
            && self.crop_scale <= 1.0
            && (steps - steps.round()).abs() < 1e-9)
        {
            return Err(format!(
                "crop_scale {}: expected one of 0.2, 0.4, 0.6, 0.8, 1.0 (crops are multiples of 40 \
                 pixels, the encoder needs multiples of 8)",
                self.crop_scale
            ));
        }
        if !(self.point_input_scale > 0.0 && self.point_input_scale.is_finite()) {
            return Err(format!(
                "point_input_scale {}: expected a finite factor > 0",
                self.point_input_scale
            ));
        }
        if self.pam.reduction == 0 {
            return Err("pam.reduction: expected at least 1".into());
        }
        if self.num_objects == 0 || self.num_points == 0 {
            return Err("num_objects and num_points: expected at least 1".into());
        }
        Ok(())
    }

    /// The refiner that goes with this estimator (same fusion widths and embedding).
    pub fn matching_refiner(&self) -> super::refiner::PoseRefineNetConfig {
        super::refiner::PoseRefineNetConfig::new(self.num_points, self.num_objects)
            .with_embedding(self.encoder.embedding)
            .with_fusion(self.fusion.clone())
            .with_head(if self.fusion == FusionConfig::new() {
                [512, 128]
            } else {
                [self.fusion.c6 / 2, 64]
            })
            .with_pam(self.pam.clone())
    }

    /// The sites that get a module (none when the PAM config has no paths).
    pub fn active_sites(&self) -> Vec<PamSite> {
        if self.pam.paths == PamPaths::None {
            Vec::new()
        } else {
            self.sites.clone()
        }
    }

    pub fn init(&self, device: &Device) -> PoseNet {
        let sites = self.active_sites();
        let feat = PoseNetFeat::new(
            &self.fusion,
            self.encoder.embedding,
            false,
            PamSite::fusion(&sites),
            &self.pam,
            device,
        );
        let c_in = self.fusion.out_channels();
        let pams = PamSite::head(&sites);
        let head = |per_object: usize| {
            Head::new(
                c_in,
                self.head,
                per_object * self.num_objects,
                pams,
                &self.pam,
                device,
            )
        };
        PoseNet {
            cnn: self.encoder.init(device),
            feat,
            head_r: head(4),
            head_t: head(3),
            head_c: head(1),
            num_objects: self.num_objects,
            centre_points: self.centre_points,
            point_input_scale: self.point_input_scale,
            offsets_from_centroid: self.offsets_from_centroid,
        }
    }
}

/// One per-point head: three 1x1 convs with ReLU (each optionally followed by a PAM) and an
/// output conv.
#[derive(Module, Debug)]
pub struct Head {
    pub conv1: Pointwise,
    pub conv2: Pointwise,
    pub conv3: Pointwise,
    pub conv4: Pointwise,
    pub pam1: Option<Pam>,
    pub pam2: Option<Pam>,
    pub pam3: Option<Pam>,
}

impl Head {
    fn new(
        c_in: usize,
        widths: [usize; 3],
        c_out: usize,
        pams: [bool; 3],
        pam: &PamConfig,
        device: &Device,
    ) -> Self {
        let [w1, w2, w3] = widths;
        let pam_at = |on: bool, c: usize| on.then(|| pam.init(c, device));
        Head {
            conv1: PointwiseConfig::new(c_in, w1).init(device),
            conv2: PointwiseConfig::new(w1, w2).init(device),
            conv3: PointwiseConfig::new(w2, w3).init(device),
            conv4: PointwiseConfig::new(w3, c_out).init(device),
            pam1: pam_at(pams[0], w1),
            pam2: pam_at(pams[1], w2),
            pam3: pam_at(pams[2], w3),
        }
    }

    /// `[B, C, N] -> [B, out, N]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        let mut x = x;
        for (conv, pam) in [
            (&self.conv1, &self.pam1),
            (&self.conv2, &self.pam2),
            (&self.conv3, &self.pam3),
        ] {
            x = relu(conv.forward(x));
            if let Some(pam) = pam {
                x = pam.forward(x);
            }
        }
        self.conv4.forward(x)
    }
}

/// Per-point predictions for the selected object of each batch item.
#[derive(Debug, Clone)]
pub struct PoseOutput {
    /// Unnormalised quaternions (w, x, y, z), `[B, N, 4]`.
    pub rotation: Tensor<3>,
    /// Translation offsets in metres, `[B, N, 3]`: point i's hypothesis is `points_i + t_i`.
    pub translation: Tensor<3>,
    /// Confidences in (0, 1), `[B, N, 1]`.
    pub confidence: Tensor<3>,
    /// The gathered colour embedding, `[B, E, N]`, input to the refiner.
    pub embedding: Tensor<3>,
}

impl PoseOutput {
    /// Batch item `i` alone, as a batch of one.
    pub fn item(&self, i: usize) -> PoseOutput {
        PoseOutput {
            rotation: self.rotation.clone().slice(i..i + 1),
            translation: self.translation.clone().slice(i..i + 1),
            confidence: self.confidence.clone().slice(i..i + 1),
            embedding: self.embedding.clone().slice(i..i + 1),
        }
    }
}

/// The estimator network.
#[derive(Module, Debug)]
pub struct PoseNet {
    pub cnn: PspNet,
    pub feat: PoseNetFeat,
    pub head_r: Head,
    pub head_t: Head,
    pub head_c: Head,
    pub num_objects: usize,
    /// See [`PoseNetConfig::centre_points`].
    pub centre_points: bool,
    /// See [`PoseNetConfig::point_input_scale`].
    pub point_input_scale: f64,
    /// See [`PoseNetConfig::offsets_from_centroid`].
    pub offsets_from_centroid: bool,
}

impl PoseNet {
    /// The estimator prepared for fixed-weight inference: its encoder's 3x3 convolutions store
    /// their weights tap-major ([`PspNet::tap_major`]). Same parameters and outputs.
    pub fn for_inference(mut self) -> Self {
        self.cnn = self.cnn.tap_major();
        self
    }

    /// Colour embedding of a batch of same-size crops at the chosen pixels:
    /// `image [B, 3, H, W]` (DenseFusion-normalised), `choose [B, N]` (flat row-major indices
    /// into the crop) -> `[B, E, N]`.
    pub fn embed(&self, image: Tensor<4>, choose: Tensor<2, Int>) -> Tensor<3> {
        let emb = self.cnn.forward(image);
        let [b, e, h, w] = emb.dims();
        let [_, n] = choose.dims();
        let index = choose.reshape([b, 1, n]).expand([b, e, n]);
        emb.reshape([b, e, h * w]).gather(2, index)
    }

    /// The point part: `points [B, N, 3]` (metres, camera frame), `emb [B, E, N]`,
    /// `obj [B]` (class index) -> per-point predictions.
    pub fn estimate(&self, points: Tensor<3>, emb: Tensor<3>, obj: Tensor<1, Int>) -> PoseOutput {
        let centred = (self.centre_points || self.offsets_from_centroid)
            .then(|| points.clone() - points.clone().mean_dim(1));
        let input = match (&centred, self.centre_points) {
            (Some(c), true) => c.clone(),
            _ => points,
        };
        let input = if self.point_input_scale == 1.0 {
            input
        } else {
            input * self.point_input_scale
        };
        let x = self.feat.forward(input.swap_dims(1, 2), emb.clone());
        let k = self.num_objects;
        let translation = select_object(self.head_t.forward(x.clone()), obj.clone(), k);
        let translation = match centred {
            Some(c) if self.offsets_from_centroid => translation - c,
            _ => translation,
        };
        PoseOutput {
            rotation: select_object(self.head_r.forward(x.clone()), obj.clone(), k),
            translation,
            confidence: select_object(sigmoid(self.head_c.forward(x)), obj, k),
            embedding: emb.detach(),
        }
    }

    /// DenseFusion's `PoseNet.forward` for a batch of same-size crops.
    pub fn forward(
        &self,
        image: Tensor<4>,
        points: Tensor<3>,
        choose: Tensor<2, Int>,
        obj: Tensor<1, Int>,
    ) -> PoseOutput {
        let emb = self.embed(image, choose);
        self.estimate(points, emb, obj)
    }
}
