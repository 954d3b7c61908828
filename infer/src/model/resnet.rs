//! DenseFusion's colour encoder: ResNet-18 without BatchNorm, dilated, output stride 8.
//!
//! Quirks kept from DenseFusion's `extractors.py` so its checkpoints load and compute the same:
//! no BatchNorm anywhere, a bare 1x1 conv as the downsample path, layers 3 and 4 at stride 1 with
//! only their second block dilated (2 and 4), 3x3 convs with padding = dilation and no bias.

use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{Initializer, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::conv::{conv2d, tap_major};

/// He-normal with fan-out, DenseFusion's init for every encoder conv: N(0, sqrt(2 / (k k c_out))).
fn he_normal(kernel: usize, c_out: usize) -> Initializer {
    Initializer::Normal {
        mean: 0.0,
        std: (2.0 / (kernel * kernel * c_out) as f64).sqrt(),
    }
}

fn conv(c_in: usize, c_out: usize, kernel: usize, stride: usize, dilation: usize) -> Conv2dConfig {
    let pad = dilation * (kernel / 2);
    Conv2dConfig::new([c_in, c_out], [kernel, kernel])
        .with_stride([stride, stride])
        .with_dilation([dilation, dilation])
        .with_padding(PaddingConfig2d::Explicit(pad, pad, pad, pad))
        .with_bias(false)
        .with_initializer(he_normal(kernel, c_out))
}

/// conv3x3 -> ReLU -> conv3x3 -> (+ identity or 1x1 downsample) -> ReLU.
#[derive(Module, Debug)]
pub struct BasicBlock {
    pub conv1: Conv2d,
    pub conv2: Conv2d,
    pub downsample: Option<Conv2d>,
}

impl BasicBlock {
    fn new(c_in: usize, c_out: usize, stride: usize, dilation: usize, device: &Device) -> Self {
        let downsample = (stride != 1 || c_in != c_out).then(|| {
            Conv2dConfig::new([c_in, c_out], [1, 1])
                .with_stride([stride, stride])
                .with_bias(false)
                .with_initializer(he_normal(1, c_out))
                .init(device)
        });
        BasicBlock {
            conv1: conv(c_in, c_out, 3, stride, dilation).init(device),
            conv2: conv(c_out, c_out, 3, 1, dilation).init(device),
            downsample,
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let out = conv2d(&self.conv2, relu(conv2d(&self.conv1, x.clone())));
        let residual = match &self.downsample {
            Some(down) => conv2d(down, x),
            None => x,
        };
        relu(out + residual)
    }
}

/// The dilated ResNet-18 trunk, `[B, 3, H, W] -> [B, 8 w, H/8, W/8]` for base width `w`
/// (64 in DenseFusion, giving 512 channels).
#[derive(Module, Debug)]
pub struct DilatedResNet18 {
    pub conv1: Conv2d,
    pub maxpool: MaxPool2d,
    pub layer1: Vec<BasicBlock>,
    pub layer2: Vec<BasicBlock>,
    pub layer3: Vec<BasicBlock>,
    pub layer4: Vec<BasicBlock>,
}

impl DilatedResNet18 {
    /// A trunk whose stages have `w, 2w, 4w, 8w` channels.
    pub fn new(width: usize, device: &Device) -> Self {
        let [w1, w2, w3, w4] = [width, 2 * width, 4 * width, 8 * width];
        let conv1 = Conv2dConfig::new([3, w1], [7, 7])
            .with_stride([2, 2])
            .with_padding(PaddingConfig2d::Explicit(3, 3, 3, 3))
            .with_bias(false)
            .with_initializer(he_normal(7, w1))
            .init(device);
        let maxpool = MaxPool2dConfig::new([3, 3])
            .with_strides([2, 2])
            .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
            .init();
        DilatedResNet18 {
            conv1,
            maxpool,
            layer1: vec![
                BasicBlock::new(w1, w1, 1, 1, device),
                BasicBlock::new(w1, w1, 1, 1, device),
            ],
            layer2: vec![
                BasicBlock::new(w1, w2, 2, 1, device),
                BasicBlock::new(w2, w2, 1, 1, device),
            ],
            layer3: vec![
                BasicBlock::new(w2, w3, 1, 1, device),
                BasicBlock::new(w3, w3, 1, 2, device),
            ],
            layer4: vec![
                BasicBlock::new(w3, w4, 1, 1, device),
                BasicBlock::new(w4, w4, 1, 4, device),
            ],
        }
    }

    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let mut x = self.maxpool.forward(relu(self.conv1.forward(x)));
        for block in self
            .layer1
            .iter()
            .chain(&self.layer2)
            .chain(&self.layer3)
            .chain(&self.layer4)
        {
            x = block.forward(x);
        }
        x
    }

    /// The trunk with its convolutions' weights stored for [`conv2d`] (see [`tap_major`]).
    pub fn tap_major(mut self) -> Self {
        for block in self
            .layer1
            .iter_mut()
            .chain(&mut self.layer2)
            .chain(&mut self.layer3)
            .chain(&mut self.layer4)
        {
            block.conv1 = tap_major(block.conv1.clone());
            block.conv2 = tap_major(block.conv2.clone());
        }
        self
    }

    /// Output channels.
    pub fn c_out(&self) -> usize {
        self.layer4[1].conv2.weight.dims()[0]
    }
}
