//! What a segmentation run is: the network, the optimiser, how many images and of what size, and
//! which augmentations (DenseFusion's `vanilla_segmentation/train.py` and `data_controller.py`).
//! Written to the run folder's `config.json`; `--resume` continues with it.

use std::path::Path;

use burn::prelude::*;
use pam_infer::model::segnet::{SEGNET_INPUT_MULTIPLE, SegNetConfig, check_scale};

use crate::error::TrainError;
use crate::schedule::cosine_annealing;

/// The augmentations of the training images (validation images are never augmented).
#[derive(Config, Debug, PartialEq)]
pub struct SegAugmentConfig {
    /// DenseFusion's random choice, with equal chances, among no flip, a horizontal flip, a
    /// vertical flip and both, applied to the image and its labels together.
    #[config(default = true)]
    pub flips: bool,
    /// Standard deviation of the Gaussian noise added to every colour value, on the 0-255
    /// scale (DenseFusion: 5 on its synthetic frames); 0 turns it off.
    #[config(default = 0.0)]
    pub pixel_noise_sigma: f32,
    /// DenseFusion's `ColorJitter(0.2, 0.2, 0.2, 0.05)` (the pose data's
    /// [`crate::data::jitter::ColorJitter`]), before the flips and the noise.
    #[config(default = false)]
    pub color_jitter: bool,
}

/// A segmentation training run.
#[derive(Config, Debug, PartialEq)]
pub struct SegTrainingConfig {
    /// The network; `num_classes` is the run's objects plus the background.
    pub segnet: SegNetConfig,
    /// Adam's learning rate, constant (DenseFusion: 1e-4).
    #[config(default = 1e-4)]
    pub learning_rate: f64,
    /// Adam's epsilon (PyTorch's and so DenseFusion's 1e-8; burn's default is 1e-5).
    #[config(default = 1e-8)]
    pub adam_epsilon: f32,
    /// Images per optimiser step, run as one real batch (BatchNorm sees them together, as
    /// DenseFusion's batch of 3). Images of different sizes in one batch go through the
    /// network in one forward pass per size and share one step.
    #[config(default = 3)]
    pub batch_size: usize,
    /// Epochs to run in total (a resumed run continues up to this many).
    #[config(default = 600)]
    pub epochs: usize,
    /// Training images per epoch, drawn without replacement from a fresh seeded shuffle of the
    /// split (DenseFusion: 5000 random ones); `None`: every frame once.
    #[config(default = "Some(5000)")]
    pub samples_per_epoch: Option<usize>,
    /// Validation images, the same seeded subset every epoch so that epochs compare
    /// (DenseFusion: 1000); `None`: the whole split.
    #[config(default = "Some(1000)")]
    pub val_samples: Option<usize>,
    /// The seed of every random choice: initialisation, order, augmentation.
    #[config(default = 0)]
    pub seed: u64,
    /// Frames are resized by this factor before training and validation (1: the frame's own
    /// size, as DenseFusion; 0.5 for CPU runs). Colours are resampled bilinearly, labels by
    /// nearest neighbour.
    #[config(default = 1.0)]
    pub image_scale: f64,
    #[config(default = "SegAugmentConfig::new()")]
    pub augment: SegAugmentConfig,
    /// Weight each class's cross-entropy terms by median frequency balancing
    /// ([`super::balance`]) instead of every pixel alike (DenseFusion's plain mean): the
    /// objects, a few percent of the pixels, are learnt as soon as the background.
    #[config(default = false)]
    pub balance_classes: bool,
    /// Training samples are cut to this `[width, height]` at a seeded uniform position, after
    /// the resize by `image_scale` and before the augmentations; both multiples of 32, so that
    /// the network computes no padding. A step then costs a fraction of a whole frame's, and
    /// the fully convolutional network still segments whole frames (validation and inference
    /// see whole frames). A side longer than the resized frame keeps the frame's. `None`: whole
    /// frames (DenseFusion).
    #[config(default = "None")]
    pub train_crop: Option<[u32; 2]>,
    /// The learning rate falls along a half cosine, from `learning_rate` at the run's first
    /// step to 0 after its last image (SGDR without restarts, Loshchilov and Hutter 2017), and
    /// is constant when false (DenseFusion). A resumed run takes the rate where it stopped;
    /// one resumed with more `epochs` follows the cosine of its new length from there.
    #[config(default = false)]
    pub cosine_decay: bool,
}

impl SegTrainingConfig {
    /// Fields added after the first release; an older `config.json` gets their defaults,
    /// which are what those runs did.
    /// (`train_crop`, an `Option`, reads as `None` when missing without this.)
    pub const ADDED_FIELDS: [&'static str; 2] = ["balance_classes", "cosine_decay"];

    /// Gives a serialised config written before [`Self::ADDED_FIELDS`] existed their defaults.
    pub fn upgrade_json(config: &mut serde_json::Value) {
        let defaults = serde_json::to_value(Self::new(SegNetConfig::cpu(2))).expect("serialises");
        scenes::io::fill_missing(config, &defaults, &Self::ADDED_FIELDS);
        if let Some(segnet) = config.get_mut("segnet") {
            SegNetConfig::upgrade_json(segnet);
        }
    }

    /// DenseFusion's vanilla segmentation (`vanilla_segmentation/train.py`): the full SegNet, Adam
    /// 1e-4, batch 3, 5000 training and 1000 validation images per epoch, 600 epochs, full-size
    /// frames, flips and pixel noise sigma 5, ColorJitter.
    pub fn densefusion(num_objects: usize) -> Self {
        Self::new(SegNetConfig::densefusion(num_objects + 1)).with_augment(
            SegAugmentConfig::new()
                .with_pixel_noise_sigma(5.0)
                .with_color_jitter(true),
        )
    }

    /// A few minutes on a CPU: the quarter-width SegNet with skip connections on 160x128 crops of
    /// half-size frames, Adam from 1e-3 (DenseFusion's 1e-4 moves too little in a few minutes)
    /// falling along a half cosine to 0 at the run's end, batches of 6, 3 epochs of 200 crops, 20
    /// validation images. A crop has a quarter of a 320x240 frame's pixels (a fifth of the
    /// padded 320x256 the network computes), and trains 4x more images a second; batches of 6
    /// train 1.2x more frames a second than DenseFusion's 3 (docs/benchmarks.md#training-speed).
    pub fn quick(num_objects: usize) -> Self {
        Self::new(SegNetConfig::cpu(num_objects + 1))
            .with_learning_rate(1e-3)
            .with_batch_size(6)
            .with_epochs(3)
            .with_samples_per_epoch(Some(200))
            .with_val_samples(Some(20))
            .with_image_scale(0.5)
            .with_train_crop(Some([160, 128]))
            .with_cosine_decay(true)
    }

    /// A preset by name (`densefusion`, `quick`).
    pub fn preset(name: &str, num_objects: usize) -> crate::Result<Self> {
        match name {
            "densefusion" => Ok(Self::densefusion(num_objects)),
            "quick" => Ok(Self::quick(num_objects)),
            other => Err(TrainError::Invalid(format!(
                "segmentation preset `{other}`: expected `densefusion` or `quick`"
            ))),
        }
    }

    /// The learning rate of the step that follows `done` of the run's `total` training images.
    pub fn learning_rate_at(&self, done: usize, total: usize) -> f64 {
        if !self.cosine_decay || total == 0 {
            return self.learning_rate;
        }
        cosine_annealing(
            self.learning_rate,
            0.0,
            (done as f64 / total as f64).min(1.0),
        )
    }

    /// Checks the config against itself and the run's `num_objects`; `file` is where it came
    /// from, for the message.
    pub fn validate(&self, file: &Path, num_objects: usize) -> crate::Result<()> {
        let fail = |field: &str, message: String| {
            Err(TrainError::Config {
                file: file.to_path_buf(),
                field: field.to_string(),
                message,
            })
        };
        if num_objects == 0 || num_objects > 255 {
            return fail(
                "objects",
                format!("{num_objects} objects; expected 1 to 255 (labels are 8-bit)"),
            );
        }
        if self.segnet.num_classes != num_objects + 1 {
            return fail(
                "segnet.num_classes",
                format!(
                    "{}: expected the {num_objects} objects plus the background = {}",
                    self.segnet.num_classes,
                    num_objects + 1
                ),
            );
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return fail(
                "learning_rate",
                format!("{}: expected a positive number", self.learning_rate),
            );
        }
        if !(self.adam_epsilon.is_finite() && self.adam_epsilon > 0.0) {
            return fail(
                "adam_epsilon",
                format!("{}: expected a positive number", self.adam_epsilon),
            );
        }
        if self.batch_size == 0 {
            return fail("batch_size", "0: expected at least 1".into());
        }
        if self.samples_per_epoch == Some(0) {
            return fail("samples_per_epoch", "0: expected at least 1".into());
        }
        if self.val_samples == Some(0) {
            return fail("val_samples", "0: expected at least 1".into());
        }
        if let Err(message) = check_scale(self.image_scale) {
            return fail("image_scale", message);
        }
        if self.segnet.input_scale != 1.0 {
            return fail(
                "segnet.input_scale",
                format!(
                    "{}: expected 1 (training reads frames already resized by image_scale, and \
                     the exported network's input_scale is the run's image_scale)",
                    self.segnet.input_scale
                ),
            );
        }
        if let Some([w, h]) = self.train_crop {
            let multiple = SEGNET_INPUT_MULTIPLE as u32;
            if w == 0 || h == 0 || w % multiple != 0 || h % multiple != 0 {
                return fail(
                    "train_crop",
                    format!(
                        "[{w}, {h}]: expected a positive [width, height], both multiples of {multiple}"
                    ),
                );
            }
        }
        let sigma = self.augment.pixel_noise_sigma;
        if !(sigma.is_finite() && sigma >= 0.0) {
            return fail(
                "augment.pixel_noise_sigma",
                format!("{sigma}: expected 0 (off) or a positive standard deviation"),
            );
        }
        Ok(())
    }
}
