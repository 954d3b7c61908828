//! What a classification run is: the network, the optimiser and its schedule, the batch, epochs and
//! points per cloud, the augmentation, the label smoothing and the seed. Written to the run
//! folder's `config.json`; `--resume` continues with it.
//!
//! The presets follow the original code: [`ClassifyTrainingConfig::pointnet`]
//! (charlesq34/pointnet `train.py`) and [`ClassifyTrainingConfig::dgcnn`] (WangYueFt/dgcnn
//! `pytorch/main.py`), with or without PAMs at the paper's sites, and
//! [`ClassifyTrainingConfig::quick`] to shorten either for a 2-core CPU.

use std::path::Path;

use burn::prelude::*;
use pam_infer::model::classify::{ClassifierConfig, DgcnnConfig, PointNetConfig};
use serde::{Deserialize, Serialize};

use crate::error::TrainError;
use crate::schedule::cosine_annealing;

/// Which network a preset builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassifierKind {
    PointNet,
    Dgcnn,
}

impl ClassifierKind {
    /// `pointnet` or `dgcnn`.
    pub fn parse(name: &str) -> crate::Result<Self> {
        match name {
            "pointnet" => Ok(ClassifierKind::PointNet),
            "dgcnn" => Ok(ClassifierKind::Dgcnn),
            other => Err(TrainError::Invalid(format!(
                "classifier `{other}`: expected `pointnet` or `dgcnn`"
            ))),
        }
    }
}

/// The optimiser and its base learning rate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum OptimizerConfig {
    /// Adam (PointNet: TensorFlow's `AdamOptimizer`, epsilon 1e-8; burn's default is 1e-5).
    Adam {
        learning_rate: f64,
        beta_1: f32,
        beta_2: f32,
        epsilon: f32,
        /// L2 penalty added to the gradient (0: none).
        weight_decay: f32,
    },
    /// SGD with momentum, as PyTorch's `optim.SGD`: the L2 penalty is added to the gradient
    /// before the momentum, and `dampening` 0 (burn's `MomentumConfig` defaults to 0.1,
    /// PyTorch to 0).
    Sgd {
        learning_rate: f64,
        momentum: f64,
        dampening: f64,
        nesterov: bool,
        weight_decay: f32,
    },
}

impl OptimizerConfig {
    /// PointNet's Adam: learning rate 1e-3, betas 0.9 / 0.999, epsilon 1e-8, no decay.
    pub fn pointnet_adam() -> Self {
        OptimizerConfig::Adam {
            learning_rate: 1e-3,
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon: 1e-8,
            weight_decay: 0.0,
        }
    }

    /// DGCNN's SGD: learning rate 0.1 (`args.lr * 100`), momentum 0.9, weight decay 1e-4.
    pub fn dgcnn_sgd() -> Self {
        OptimizerConfig::Sgd {
            learning_rate: 0.1,
            momentum: 0.9,
            dampening: 0.0,
            nesterov: false,
            weight_decay: 1e-4,
        }
    }

    /// The base learning rate (the schedule's start).
    pub fn learning_rate(&self) -> f64 {
        match self {
            OptimizerConfig::Adam { learning_rate, .. }
            | OptimizerConfig::Sgd { learning_rate, .. } => *learning_rate,
        }
    }
}

/// How the learning rate moves over the epochs (one value per epoch).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LrSchedule {
    Constant,
    /// `max(base * factor^floor((epoch - 1) / every_epochs), floor)`: PointNet's staircase
    /// `exponential_decay` (0.7 every 200,000 samples, about 20 ModelNet40 epochs), clipped
    /// at 1e-5.
    Step {
        every_epochs: usize,
        factor: f64,
        floor: f64,
    },
    /// PyTorch's `CosineAnnealingLR(T_max = epochs, eta_min = min_lr)` stepped once per
    /// epoch: `min + (base - min) (1 + cos(pi (epoch - 1) / epochs)) / 2`. (DGCNN's script
    /// calls `scheduler.step()` before each epoch, so its first epoch already runs one step
    /// down; here the first epoch runs at the base rate, as current PyTorch orders it.)
    Cosine {
        min_lr: f64,
    },
}

impl LrSchedule {
    /// The learning rate of `epoch` (1-based) of `epochs`, from `base`.
    pub fn learning_rate(&self, base: f64, epoch: usize, epochs: usize) -> f64 {
        let done = epoch.saturating_sub(1);
        match *self {
            LrSchedule::Constant => base,
            LrSchedule::Step {
                every_epochs,
                factor,
                floor,
            } => {
                let steps = done / every_epochs.max(1);
                (base * factor.powi(steps as i32)).max(floor)
            }
            LrSchedule::Cosine { min_lr } => {
                cosine_annealing(base, min_lr, done as f64 / epochs.max(1) as f64)
            }
        }
    }
}

/// The augmentations of the training clouds (test clouds are never augmented). They apply in
/// this order: rotation, scale and shift, jitter, point shuffle.
#[derive(Config, Debug, PartialEq)]
pub struct ClassifyAugmentConfig {
    /// PointNet's `rotate_point_cloud`: a rotation by an angle drawn from U(0, 2 pi) about the
    /// up axis.
    #[config(default = false)]
    pub rotate_up: bool,
    /// The up axis, 0 = x, 1 = y, 2 = z (PointNet rotates about y, ModelNet40's up axis in its
    /// HDF5 files).
    #[config(default = 1)]
    pub up_axis: usize,
    /// DGCNN's `translate_pointcloud` scale: every axis multiplied by its own factor from
    /// U(min, max) (DGCNN: 2/3, 3/2); `None`: off.
    #[config(default = "None")]
    pub scale: Option<[f32; 2]>,
    /// DGCNN's shift: every axis moved by its own U(-shift, shift) (DGCNN: 0.2); 0: off.
    #[config(default = 0.0)]
    pub shift: f32,
    /// PointNet's `jitter_point_cloud`: Gaussian noise of this standard deviation on every
    /// coordinate (0.01), clipped to `±jitter_clip`; 0: off.
    #[config(default = 0.0)]
    pub jitter_sigma: f32,
    #[config(default = 0.05)]
    pub jitter_clip: f32,
    /// DGCNN's `np.random.shuffle` of the points of a cloud.
    #[config(default = false)]
    pub shuffle_points: bool,
}

impl ClassifyAugmentConfig {
    /// PointNet's: rotation about the up axis, jitter sigma 0.01 clipped at 0.05.
    pub fn pointnet() -> Self {
        ClassifyAugmentConfig::new()
            .with_rotate_up(true)
            .with_jitter_sigma(0.01)
    }

    /// DGCNN's: per-axis scale U(2/3, 3/2) and shift U(-0.2, 0.2), shuffled points.
    pub fn dgcnn() -> Self {
        ClassifyAugmentConfig::new()
            .with_scale(Some([2.0 / 3.0, 1.5]))
            .with_shift(0.2)
            .with_shuffle_points(true)
    }
}

/// A classification training run.
#[derive(Config, Debug, PartialEq)]
pub struct ClassifyTrainingConfig {
    /// The network; its `num_classes` must be the data set's class count.
    pub classifier: ClassifierConfig,
    #[config(default = "OptimizerConfig::pointnet_adam()")]
    pub optimizer: OptimizerConfig,
    #[config(default = "LrSchedule::Constant")]
    pub schedule: LrSchedule,
    /// Clouds per optimiser step. The last partial batch of an epoch is dropped in training
    /// (as both originals: BatchNorm needs more than one cloud) and kept in evaluation.
    #[config(default = 32)]
    pub batch_size: usize,
    /// Epochs to run in total (a resumed run continues up to this many).
    #[config(default = 250)]
    pub epochs: usize,
    /// Points per cloud (the first this many of each cloud the data gives).
    #[config(default = 1024)]
    pub points: usize,
    /// Move every cloud to the unit sphere as it is read (PointNet++'s loader). `false` keeps
    /// the file's coordinates: sets written with `pam-render clouds --scale-mm`, whose sizes
    /// tell classes apart.
    #[config(default = true)]
    pub normalize: bool,
    #[config(default = "ClassifyAugmentConfig::new()")]
    pub augment: ClassifyAugmentConfig,
    /// DGCNN's label smoothing: the target is `1 - eps` for the true class and
    /// `eps / (classes - 1)` for each other one; 0: plain cross-entropy.
    #[config(default = 0.0)]
    pub label_smoothing: f64,
    /// The seed of every random choice: initialisation, order, augmentation, dropout.
    #[config(default = 0)]
    pub seed: u64,
}

impl ClassifyTrainingConfig {
    /// PointNet as trained by charlesq34/pointnet: Adam 1e-3, batch 32, 250 epochs, the rate
    /// times 0.7 every 20 epochs down to 1e-5, the feature-transform regulariser (part of the
    /// network's output), rotation and jitter. `pam`: PAMs at the paper's sites (after the 64-,
    /// 128- and 1024-d shared-MLP outputs).
    pub fn pointnet(num_classes: usize, pam: bool) -> Self {
        let net = if pam {
            PointNetConfig::new()
        } else {
            PointNetConfig::plain()
        };
        Self::new(ClassifierConfig::PointNet(
            net.with_num_classes(num_classes),
        ))
        .with_optimizer(OptimizerConfig::pointnet_adam())
        .with_schedule(LrSchedule::Step {
            every_epochs: 20,
            factor: 0.7,
            floor: 1e-5,
        })
        .with_augment(ClassifyAugmentConfig::pointnet())
    }

    /// DGCNN as trained by WangYueFt/dgcnn: SGD 0.1 with momentum 0.9 and weight decay 1e-4,
    /// cosine to 1e-3 over 250 epochs, batch 32, label smoothing 0.2, scale and shift,
    /// shuffled points. `pam`: PAMs at the paper's sites (after each EdgeConv).
    pub fn dgcnn(num_classes: usize, pam: bool) -> Self {
        let net = if pam {
            DgcnnConfig::new()
        } else {
            DgcnnConfig::plain()
        };
        Self::new(ClassifierConfig::Dgcnn(net.with_num_classes(num_classes)))
            .with_optimizer(OptimizerConfig::dgcnn_sgd())
            .with_schedule(LrSchedule::Cosine { min_lr: 1e-3 })
            .with_label_smoothing(0.2)
            .with_augment(ClassifyAugmentConfig::dgcnn())
    }

    /// The same run shortened for a 2-core CPU: 12 epochs of 512 points per cloud (half the
    /// multiplies of 1024), PointNet's decay every 4 epochs (the cosine follows the epoch count
    /// by itself). Everything else is the original's.
    pub fn quick(mut self) -> Self {
        self.points = 512;
        self.schedule = match self.schedule {
            LrSchedule::Step { factor, floor, .. } => LrSchedule::Step {
                every_epochs: 4,
                factor,
                floor,
            },
            other => other,
        };
        self.with_epochs(12)
    }

    /// A preset by name: `original` or `quick`, for `kind`, with or without PAMs.
    pub fn preset(
        kind: ClassifierKind,
        name: &str,
        pam: bool,
        num_classes: usize,
    ) -> crate::Result<Self> {
        let base = match kind {
            ClassifierKind::PointNet => Self::pointnet(num_classes, pam),
            ClassifierKind::Dgcnn => Self::dgcnn(num_classes, pam),
        };
        match name {
            "original" => Ok(base),
            "quick" => Ok(base.quick()),
            other => Err(TrainError::Invalid(format!(
                "classification preset `{other}`: expected `original` or `quick`"
            ))),
        }
    }

    /// The network's class count.
    pub fn num_classes(&self) -> usize {
        match &self.classifier {
            ClassifierConfig::PointNet(c) => c.num_classes,
            ClassifierConfig::Dgcnn(c) => c.num_classes,
        }
    }

    /// The learning rate of `epoch` (1-based).
    pub fn learning_rate(&self, epoch: usize) -> f64 {
        self.schedule
            .learning_rate(self.optimizer.learning_rate(), epoch, self.epochs)
    }

    /// Reads a config JSON file and checks it against the data's `num_classes`.
    pub fn load_checked(path: &Path, num_classes: usize) -> crate::Result<Self> {
        let config: Self = scenes::io::read_json(path)?;
        config.validate(path, num_classes)?;
        Ok(config)
    }

    /// Checks the config against itself and the data's `num_classes`; `file` is where it came
    /// from, for the message.
    pub fn validate(&self, file: &Path, num_classes: usize) -> crate::Result<()> {
        let fail = |field: &str, message: String| {
            Err(TrainError::Config {
                file: file.to_path_buf(),
                field: field.to_string(),
                message,
            })
        };
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if self.num_classes() != num_classes || num_classes < 2 {
            return fail(
                "classifier.num_classes",
                format!(
                    "{}: expected the data's {num_classes} classes (at least 2)",
                    self.num_classes()
                ),
            );
        }
        if let ClassifierConfig::Dgcnn(c) = &self.classifier
            && (c.k == 0 || c.k > self.points)
        {
            return fail(
                "classifier.k",
                format!("{}: expected 1 to `points` = {}", c.k, self.points),
            );
        }
        match &self.optimizer {
            OptimizerConfig::Adam {
                learning_rate,
                beta_1,
                beta_2,
                epsilon,
                weight_decay,
            } => {
                if !positive(*learning_rate) {
                    return fail(
                        "optimizer.learning_rate",
                        format!("{learning_rate}: expected a positive number"),
                    );
                }
                for (name, b) in [("optimizer.beta_1", beta_1), ("optimizer.beta_2", beta_2)] {
                    if !(0.0..1.0).contains(b) {
                        return fail(name, format!("{b}: expected a value in [0, 1)"));
                    }
                }
                if !positive(f64::from(*epsilon)) {
                    return fail(
                        "optimizer.epsilon",
                        format!("{epsilon}: expected a positive number"),
                    );
                }
                if !(weight_decay.is_finite() && *weight_decay >= 0.0) {
                    return fail(
                        "optimizer.weight_decay",
                        format!("{weight_decay}: expected 0 or a positive number"),
                    );
                }
            }
            OptimizerConfig::Sgd {
                learning_rate,
                momentum,
                dampening,
                weight_decay,
                ..
            } => {
                if !positive(*learning_rate) {
                    return fail(
                        "optimizer.learning_rate",
                        format!("{learning_rate}: expected a positive number"),
                    );
                }
                for (name, v) in [
                    ("optimizer.momentum", momentum),
                    ("optimizer.dampening", dampening),
                ] {
                    if !(0.0..1.0).contains(v) {
                        return fail(name, format!("{v}: expected a value in [0, 1)"));
                    }
                }
                if !(weight_decay.is_finite() && *weight_decay >= 0.0) {
                    return fail(
                        "optimizer.weight_decay",
                        format!("{weight_decay}: expected 0 or a positive number"),
                    );
                }
            }
        }
        match self.schedule {
            LrSchedule::Constant => {}
            LrSchedule::Step {
                every_epochs,
                factor,
                floor,
            } => {
                if every_epochs == 0 {
                    return fail("schedule.every_epochs", "0: expected at least 1".into());
                }
                if !(positive(factor) && factor <= 1.0) {
                    return fail(
                        "schedule.factor",
                        format!("{factor}: expected a factor in (0, 1]"),
                    );
                }
                if !(floor.is_finite() && floor >= 0.0) {
                    return fail(
                        "schedule.floor",
                        format!("{floor}: expected 0 or a positive rate"),
                    );
                }
            }
            LrSchedule::Cosine { min_lr } => {
                if !(min_lr.is_finite() && min_lr >= 0.0) {
                    return fail(
                        "schedule.min_lr",
                        format!("{min_lr}: expected 0 or a positive rate"),
                    );
                }
            }
        }
        if self.batch_size < 2 {
            return fail(
                "batch_size",
                format!(
                    "{}: expected at least 2 (BatchNorm needs more than one cloud per batch)",
                    self.batch_size
                ),
            );
        }
        if self.points == 0 {
            return fail("points", "0: expected at least 1".into());
        }
        if !(0.0..1.0).contains(&self.label_smoothing) {
            return fail(
                "label_smoothing",
                format!("{}: expected a value in [0, 1)", self.label_smoothing),
            );
        }
        let a = &self.augment;
        if a.up_axis > 2 {
            return fail(
                "augment.up_axis",
                format!("{}: expected 0 (x), 1 (y) or 2 (z)", a.up_axis),
            );
        }
        if let Some([lo, hi]) = a.scale
            && !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi)
        {
            return fail(
                "augment.scale",
                format!("[{lo}, {hi}]: expected 0 < min <= max"),
            );
        }
        for (name, v) in [
            ("augment.shift", a.shift),
            ("augment.jitter_sigma", a.jitter_sigma),
            ("augment.jitter_clip", a.jitter_clip),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return fail(name, format!("{v}: expected 0 (off) or a positive number"));
            }
        }
        Ok(())
    }
}
