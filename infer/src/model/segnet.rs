//! DenseFusion's vanilla SegNet (`vanilla_segmentation/segnet.py`): the per-pixel object
//! segmentation that gives the LineMOD evaluation its masks.
//!
//! An encoder of five conv stages, each ending in a 2x2 max-pool that keeps the argmax indices,
//! and a mirrored decoder that max-unpools with those indices (values go back to where the
//! maxima were, zeros elsewhere) before each stage. Every conv is 3x3, padding 1, with bias,
//! followed by BatchNorm (momentum 0.1) and ReLU, except the last, which gives the logits.
//! [`SegNetConfig::skip_connections`] (off in DenseFusion's) adds each encoder stage's output to
//! its decoder stage's unpooled input, as LinkNet does.
//!
//! Parameter paths against DenseFusion's `vanilla_segmentation/segnet.py` (stage `S` and layer
//! `L` counted from 1; `n_S` the layers of stage `S`):
//!
//! | DenseFusion | here |
//! |---|---|
//! | `convSL.*`, `bnSL.{weight, bias}` | `encoder.(S-1).(L-1).conv.*`, `….bn.{gamma, beta}` |
//! | `convSLd.*`, `bnSLd.*` (S = 5..1) | `decoder.(5-S).(n_S-L).conv.*`, `….bn.*` |
//! | `conv11d.*` (no BatchNorm) | `logits.*` |

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;
use burn::tensor::activation::relu;
use burn::tensor::module::max_pool2d_with_indices;
use burn::tensor::ops::MaxPoolOptions;

use super::conv::conv2d;

/// Convs per encoder stage (the decoder mirrors them), as in SegNet / DenseFusion.
const STAGE_DEPTHS: [usize; 5] = [2, 2, 3, 3, 3];

/// Each pooling halves the resolution, so inputs must be multiples of `2^5`.
pub const SEGNET_INPUT_MULTIPLE: usize = 1 << STAGE_DEPTHS.len();

/// Channels of encoder stage `s` (0-based): `w, 2w, 4w, 8w, 8w`, doubling but capped at 8w.
fn stage_width(width: usize, s: usize) -> usize {
    width << s.min(3)
}

/// A resize factor for frames, as [`SegNetConfig::input_scale`] and a training run's
/// `image_scale` take: finite, in `(0, 4]`; the error says what it got.
pub fn check_scale(scale: f64) -> Result<(), String> {
    if scale.is_finite() && scale > 0.0 && scale <= 4.0 {
        Ok(())
    } else {
        Err(format!("{scale}: expected a factor in (0, 4]"))
    }
}

/// Configuration of a [`SegNet`]. The defaults are DenseFusion's.
#[derive(Config, Debug, PartialEq)]
pub struct SegNetConfig {
    /// Output classes, background included (DenseFusion: 22 = background + 21 YCB objects).
    pub num_classes: usize,
    /// Channels of the first stage; later stages have 2x, 4x, 8x and 8x this.
    #[config(default = 64)]
    pub width: usize,
    /// Channels of the input image.
    #[config(default = 3)]
    pub in_channels: usize,
    /// BatchNorm momentum of the running statistics (PyTorch's convention; DenseFusion's 0.1).
    #[config(default = 0.1)]
    pub bn_momentum: f64,
    /// Frames are resized by this factor before they go through the network, and the logits
    /// are resized back to the frame's size: a network trained on frames resized by `s` (the
    /// training run's `image_scale`) sees objects at the size it learnt them.
    #[config(default = 1.0)]
    pub input_scale: f64,
    /// Each decoder stage adds the output of its encoder stage (before that stage's pooling)
    /// to the unpooled features, as LinkNet does (Chaurasia and Culurciello 2017): the decoder
    /// sees the full-resolution features of every stage instead of only where the maxima were,
    /// which recovers object borders and trains in fewer steps. No parameters are added; false
    /// is DenseFusion's SegNet.
    #[config(default = false)]
    pub skip_connections: bool,
}

impl SegNetConfig {
    /// Fields added after the first release; an older card gets their defaults, which are
    /// what those networks were run with.
    pub const ADDED_FIELDS: [&'static str; 2] = ["input_scale", "skip_connections"];

    /// Gives a serialised config written before [`Self::ADDED_FIELDS`] existed their defaults.
    pub fn upgrade_json(config: &mut serde_json::Value) {
        let defaults = serde_json::to_value(Self::new(2)).expect("config serialises");
        scenes::io::fill_missing(config, &defaults, &Self::ADDED_FIELDS);
    }

    /// [`Self::upgrade_json`] for a network whose file recorded the scale it was trained at
    /// (`trained_at`, a training run's `image_scale`): a missing `input_scale` is that scale.
    pub fn upgrade_json_trained_at(
        config: &mut serde_json::Value,
        trained_at: Option<serde_json::Value>,
    ) {
        if let (Some(scale), Some(fields)) = (trained_at, config.as_object_mut())
            && !fields.contains_key("input_scale")
        {
            fields.insert("input_scale".into(), scale);
        }
        Self::upgrade_json(config);
    }

    /// Checks what the types cannot: the input scale.
    pub fn validate(&self) -> Result<(), String> {
        check_scale(self.input_scale).map_err(|message| format!("input_scale {message}"))
    }

    /// DenseFusion's SegNet (width 64, 29.46 M parameters for 22 classes).
    pub fn densefusion(num_classes: usize) -> Self {
        Self::new(num_classes)
    }

    /// A quarter-width SegNet (width 16, ~1/16 of the parameters and compute) for CPU users,
    /// with [`Self::skip_connections`].
    pub fn cpu(num_classes: usize) -> Self {
        Self::new(num_classes)
            .with_width(16)
            .with_skip_connections(true)
    }

    /// Builds the network with PyTorch's default initialisation (burn's conv default is the
    /// same Kaiming-uniform bound `1/sqrt(fan_in)`; BatchNorm starts at gamma 1, beta 0), which
    /// is what DenseFusion's SegNet uses.
    pub fn init(&self, device: &Device) -> SegNet {
        let w = self.width;
        let encoder = STAGE_DEPTHS
            .iter()
            .enumerate()
            .map(|(s, &depth)| {
                let c_out = stage_width(w, s);
                let c_in = if s == 0 {
                    self.in_channels
                } else {
                    stage_width(w, s - 1)
                };
                (0..depth)
                    .map(|l| self.block(if l == 0 { c_in } else { c_out }, c_out, device))
                    .collect()
            })
            .collect();
        // Decoder stage for encoder stage s: its convs stay at s's width, except the stage's
        // last, which narrows to the width of stage s-1. The very last conv (to the logits) has
        // no BatchNorm, so the first stage's decoder keeps one block fewer.
        let decoder = (0..STAGE_DEPTHS.len())
            .rev()
            .map(|s| {
                let c = stage_width(w, s);
                let c_next = if s == 0 { c } else { stage_width(w, s - 1) };
                let blocks = if s == 0 {
                    STAGE_DEPTHS[0] - 1
                } else {
                    STAGE_DEPTHS[s]
                };
                (0..blocks)
                    .map(|l| {
                        self.block(c, if l + 1 == STAGE_DEPTHS[s] { c_next } else { c }, device)
                    })
                    .collect()
            })
            .collect();
        SegNet {
            encoder,
            decoder,
            logits: conv3x3(w, self.num_classes).init(device),
            skip_connections: self.skip_connections,
        }
    }

    fn block(&self, c_in: usize, c_out: usize, device: &Device) -> ConvBnRelu {
        ConvBnRelu {
            conv: conv3x3(c_in, c_out).init(device),
            bn: BatchNormConfig::new(c_out)
                .with_momentum(self.bn_momentum)
                .init(device),
        }
    }
}

fn conv3x3(c_in: usize, c_out: usize) -> Conv2dConfig {
    Conv2dConfig::new([c_in, c_out], [3, 3]).with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
}

/// Conv 3x3 (pad 1, bias) -> BatchNorm -> ReLU.
#[derive(Module, Debug)]
pub struct ConvBnRelu {
    pub conv: Conv2d,
    pub bn: BatchNorm,
}

impl ConvBnRelu {
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        relu(self.bn.forward(conv2d(&self.conv, x)))
    }
}

/// DenseFusion's SegNet, `[B, C_in, H, W] -> [B, num_classes, H, W]` logits.
#[derive(Module, Debug)]
pub struct SegNet {
    /// Five stages of [`ConvBnRelu`], each followed by a 2x2 max-pool.
    pub encoder: Vec<Vec<ConvBnRelu>>,
    /// The mirrored stages, deepest first, each preceded by a max-unpool.
    pub decoder: Vec<Vec<ConvBnRelu>>,
    /// The last 3x3 conv, width -> classes, with no BatchNorm or activation.
    pub logits: Conv2d,
    /// [`SegNetConfig::skip_connections`].
    #[module(skip)]
    pub skip_connections: bool,
}

impl SegNet {
    /// Per-pixel class logits (not normalised; softmax over dim 1 gives probabilities).
    ///
    /// `image` is `[B, C_in, H, W]` with H and W multiples of [`SEGNET_INPUT_MULTIPLE`] (32), so
    /// that every pooling halves the size exactly and every unpool restores it (pad the image
    /// first, as `segmentation::segment` does). Panics otherwise.
    ///
    /// BatchNorm uses batch statistics (and updates the running ones) on an autodiff device
    /// unless the module is `valid()`; call `valid()` for inference.
    pub fn forward(&self, image: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = image.dims();
        assert!(
            h % SEGNET_INPUT_MULTIPLE == 0 && w % SEGNET_INPUT_MULTIPLE == 0 && h > 0 && w > 0,
            "SegNet input is {h}x{w} (HxW); both must be positive multiples of {SEGNET_INPUT_MULTIPLE}"
        );
        let mut x = image;
        let mut pooled = Vec::with_capacity(self.encoder.len());
        for stage in &self.encoder {
            for block in stage {
                x = block.forward(x);
            }
            let [_, _, h, w] = x.dims();
            let skip = self.skip_connections.then(|| x.clone());
            let (down, indices) = max_pool2d_with_indices(x, MaxPoolOptions::new([2, 2]));
            pooled.push((indices, [h, w], skip));
            x = down;
        }
        for stage in &self.decoder {
            let (indices, size, skip) = pooled.pop().expect("one pooling per decoder stage");
            x = max_unpool2d(x, indices, size);
            if let Some(skip) = skip {
                x = x + skip;
            }
            for block in stage {
                x = block.forward(x);
            }
        }
        conv2d(&self.logits, x)
    }

    /// Output classes, background included.
    pub fn num_classes(&self) -> usize {
        self.logits.weight.dims()[0]
    }
}

/// PyTorch's `max_unpool2d`: puts each value of `x` `[B, C, h, w]` at the position `indices`
/// names (flat `row * W + col` within its channel's `H x W` plane, as
/// `max_pool2d_with_indices` returns them) of a zero `[B, C, H, W]` tensor, with
/// `output_size = [H, W]`.
///
/// Written as a scatter-add into zeros: exact when the indices of a plane are distinct, as they
/// are after a non-overlapping 2x2 pooling, and differentiable (its backward gathers the output
/// gradient at the indices, so `d sum(unpool(x)) / dx` is all ones).
pub fn max_unpool2d(x: Tensor<4>, indices: Tensor<4, Int>, output_size: [usize; 2]) -> Tensor<4> {
    let [b, c, h, w] = x.dims();
    let [out_h, out_w] = output_size;
    let zeros = Tensor::<3>::zeros([b, c, out_h * out_w], &x.device());
    zeros
        .scatter(
            2,
            indices.reshape([b, c, h * w]),
            x.reshape([b, c, h * w]),
            IndexingUpdateOp::Add,
        )
        .reshape([b, c, out_h, out_w])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::weights::named::trainable_params;

    #[test]
    fn densefusion_segnet_has_29_455_702_parameters_for_22_classes() {
        let _rng = crate::device_rng::lock();
        // DenseFusion's layer table (vanilla_segmentation/segnet.py), (in, out) per conv+BN.
        let encoder = [
            (3, 64),
            (64, 64),
            (64, 128),
            (128, 128),
            (128, 256),
            (256, 256),
            (256, 256),
            (256, 512),
            (512, 512),
            (512, 512),
            (512, 512),
            (512, 512),
            (512, 512),
        ];
        let decoder = [
            (512, 512),
            (512, 512),
            (512, 512),
            (512, 512),
            (512, 512),
            (512, 256),
            (256, 256),
            (256, 256),
            (256, 128),
            (128, 128),
            (128, 64),
            (64, 64),
        ];
        let conv = |c_in: usize, c_out: usize| c_in * c_out * 9 + c_out;
        let conv_bn: usize = encoder
            .iter()
            .chain(&decoder)
            .map(|&(i, o)| conv(i, o) + 2 * o)
            .sum();
        let expected = conv_bn + conv(64, 22);
        assert_eq!(expected, 29_455_702);

        let net = SegNetConfig::densefusion(22).init(&Device::default());
        assert_eq!(trainable_params(&net), expected);
        assert_eq!(net.num_classes(), 22);
    }

    #[test]
    fn widths_follow_the_layer_table() {
        let _rng = crate::device_rng::lock();
        let net = SegNetConfig::new(5).with_width(2).init(&Device::default());
        let io = |stage: &Vec<ConvBnRelu>| -> Vec<[usize; 2]> {
            stage
                .iter()
                .map(|b| {
                    let [o, i, _, _] = b.conv.weight.dims();
                    [i, o]
                })
                .collect()
        };
        let enc: Vec<_> = net.encoder.iter().map(io).collect();
        assert_eq!(
            enc,
            vec![
                vec![[3, 2], [2, 2]],
                vec![[2, 4], [4, 4]],
                vec![[4, 8], [8, 8], [8, 8]],
                vec![[8, 16], [16, 16], [16, 16]],
                vec![[16, 16], [16, 16], [16, 16]],
            ]
        );
        let dec: Vec<_> = net.decoder.iter().map(io).collect();
        assert_eq!(
            dec,
            vec![
                vec![[16, 16], [16, 16], [16, 16]],
                vec![[16, 16], [16, 16], [16, 8]],
                vec![[8, 8], [8, 8], [8, 4]],
                vec![[4, 4], [4, 2]],
                vec![[2, 2]],
            ]
        );
        assert_eq!(net.logits.weight.dims(), [5, 2, 3, 3]);
    }
}
