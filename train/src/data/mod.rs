//! The data pipeline of training: annotated frames in, DenseFusion training samples out.
//!
//! - [`source`]: where frames come from ([`FrameSource`]; a BOP split, frames in memory).
//! - [`objects`]: the run's objects ([`ObjectTable`]: class index, symmetric flag, a pool of
//!   surface points in metres).
//! - [`options`]: how samples are made ([`SampleOptions`]: N, M, the crop rule and the
//!   augmentations, with DenseFusion's LineMod and YCB-Video presets).
//! - [`mod@sample`]: one sample from one instance ([`sample()`], [`PoseSample`], [`Skip`]).
//! - [`jitter`] and [`paste`]: the colour jitter and the background and occlusion pasting.
//! - [`index`] and [`loader`]: the (frame, instance) items and the seeded, parallel,
//!   resumable epochs the training loop consumes ([`Loader`]).
//! - [`batch`]: samples grouped by crop size into batches ([`SizeBatcher`]).
//!
//! Units: millimetres in the frames (depth, poses), metres in the samples.

pub mod batch;
pub mod index;
pub mod jitter;
pub mod loader;
pub mod objects;
pub mod online;
pub mod options;
pub mod paste;
pub mod real;
pub mod sample;
pub mod seeds;
pub mod source;

pub use batch::{SizeBatcher, stack_tensors};
pub use index::{Item, ItemIndex};
pub use jitter::ColorJitter;
pub use loader::{Epoch, Loaded, Loader, LoaderOptions};
pub use objects::{ObjectEntry, ObjectTable};
pub use online::{OnlineOptions, OnlineRenderSource, OnlineStats};
pub use options::{Augmentation, CropRule, Occlusion, SampleOptions};
pub use paste::{BackgroundSource, FrameBackgrounds, ImageFolder, Pastes};
pub use real::{LinemodFrames, LinemodSource, YcbvFrames, YcbvSource};
pub use sample::{PoseSample, PoseTensors, SampleSource, Sampled, Skip, sample, sample_with};
pub use source::{BopSource, FrameList, FrameSource, InstanceInfo};
