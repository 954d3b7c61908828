//! DenseFusion's PSPNet: the dilated ResNet-18, a pyramid pooling module and three upsampling
//! stages, giving a per-pixel colour embedding (log-probabilities over 32 channels) at the crop's
//! full resolution.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PRelu, PReluConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::{log_softmax, relu};
use burn::tensor::module::adaptive_avg_pool2d;

use super::conv::{conv2d, tap_major};
use super::layers::dropout2d;
use super::resize::resize_bilinear;
use super::resnet::DilatedResNet18;

/// Widths of the colour encoder. The default is DenseFusion's.
#[derive(Config, Debug, PartialEq)]
pub struct EncoderConfig {
    /// ResNet base width (stages have w, 2w, 4w, 8w channels).
    #[config(default = 64)]
    pub width: usize,
    /// Output channels of the PSP bottleneck.
    #[config(default = 1024)]
    pub psp_out: usize,
    /// Output channels of the three upsampling stages.
    #[config(default = "[256, 64, 64]")]
    pub up: [usize; 3],
    /// Channels of the per-pixel embedding.
    #[config(default = 32)]
    pub embedding: usize,
    /// DenseFusion's unused classifier (Linear 256->256, ReLU, Linear 256->21). It is never
    /// called, but its 71,189 parameters are in DenseFusion's checkpoints and in the paper's
    /// 21.44 M, so the faithful configuration keeps it.
    #[config(default = true)]
    pub unused_classifier: bool,
}

impl EncoderConfig {
    pub fn init(&self, device: &Device) -> PspNet {
        let feats = DilatedResNet18::new(self.width, device);
        let c = feats.c_out();
        let [u1, u2, u3] = self.up;
        PspNet {
            feats,
            psp: PspModule {
                stages: PSP_SIZES
                    .iter()
                    .map(|_| {
                        Conv2dConfig::new([c, c], [1, 1])
                            .with_bias(false)
                            .init(device)
                    })
                    .collect(),
                bottleneck: Conv2dConfig::new([c * (PSP_SIZES.len() + 1), self.psp_out], [1, 1])
                    .init(device),
            },
            up_1: PspUpsample::new(self.psp_out, u1, device),
            up_2: PspUpsample::new(u1, u2, device),
            up_3: PspUpsample::new(u2, u3, device),
            final_conv: Conv2dConfig::new([u3, self.embedding], [1, 1]).init(device),
            classifier: self.unused_classifier.then(|| UnusedClassifier {
                fc1: LinearConfig::new(256, 256).init(device),
                fc2: LinearConfig::new(256, 21).init(device),
            }),
        }
    }
}

/// Pyramid bin sizes.
const PSP_SIZES: [usize; 4] = [1, 2, 3, 6];

/// Pyramid pooling: pooled priors at 1x1, 2x2, 3x3 and 6x6, upsampled back and fused.
#[derive(Module, Debug)]
pub struct PspModule {
    pub stages: Vec<Conv2d>,
    pub bottleneck: Conv2d,
}

impl PspModule {
    pub fn forward(&self, feats: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = feats.dims();
        let mut priors: Vec<Tensor<4>> = PSP_SIZES
            .iter()
            .zip(&self.stages)
            .map(|(&size, conv)| {
                let pooled = conv2d(conv, adaptive_avg_pool2d(feats.clone(), [size, size]));
                // PyTorch's F.upsample default, align_corners = false.
                resize_bilinear(pooled, [h, w], false)
            })
            .collect();
        priors.push(feats);
        relu(conv2d(&self.bottleneck, Tensor::cat(priors, 1)))
    }
}

/// Bilinear x2 (align_corners = true, as DenseFusion's `nn.Upsample`), 3x3 conv, PReLU.
#[derive(Module, Debug)]
pub struct PspUpsample {
    pub conv: Conv2d,
    pub act: PRelu,
}

impl PspUpsample {
    fn new(c_in: usize, c_out: usize, device: &Device) -> Self {
        PspUpsample {
            conv: Conv2dConfig::new([c_in, c_out], [3, 3])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(device),
            act: PReluConfig::new().init(device),
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = x.dims();
        let up = resize_bilinear(x, [2 * h, 2 * w], true);
        self.act.forward(conv2d(&self.conv, up))
    }
}

/// Parameters DenseFusion defines and never uses (see [`EncoderConfig::unused_classifier`]).
#[derive(Module, Debug)]
pub struct UnusedClassifier {
    pub fc1: Linear,
    pub fc2: Linear,
}

/// The colour encoder-decoder, `[B, 3, H, W] -> [B, E, H, W]` (H and W multiples of 8).
#[derive(Module, Debug)]
pub struct PspNet {
    pub feats: DilatedResNet18,
    pub psp: PspModule,
    pub up_1: PspUpsample,
    pub up_2: PspUpsample,
    pub up_3: PspUpsample,
    pub final_conv: Conv2d,
    pub classifier: Option<UnusedClassifier>,
}

impl PspNet {
    /// Log-probabilities over the embedding channels, per pixel.
    pub fn forward(&self, image: Tensor<4>) -> Tensor<4> {
        let p = self.psp.forward(self.feats.forward(image));
        let p = self.up_1.forward(dropout2d(p, 0.3));
        let p = self.up_2.forward(dropout2d(p, 0.15));
        let p = self.up_3.forward(dropout2d(p, 0.15));
        log_softmax(conv2d(&self.final_conv, p), 1)
    }

    /// The network with its 3x3 convolutions' weights stored for the inference path
    /// ([`tap_major`]): same parameters, same outputs, faster on the CPU. Done once at load.
    pub fn tap_major(mut self) -> Self {
        self.feats = self.feats.tap_major();
        for up in [&mut self.up_1, &mut self.up_2, &mut self.up_3] {
            up.conv = tap_major(up.conv.clone());
        }
        self
    }
}
