//! The clouds of a classification run: where they come from ([`ClassSamples`]), which an epoch
//! visits in which order, how a training cloud is augmented, and how clouds become the
//! network's `[B, 3, N]` input.
//!
//! Every random choice comes from a seed derived from the run seed and its coordinates
//! ([`derive_seed`]): the epoch's order from (seed, epoch), a cloud's augmentation from (seed,
//! epoch, batch index, item in the batch), each augmentation from its own sub-stream of that.
//! So a cloud is augmented the same way however many threads build the batch, and a resumed
//! run draws what an uninterrupted one would.

use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use burn::prelude::*;

use super::config::ClassifyAugmentConfig;
use crate::data::seeds::derive_seed;
use crate::error::{Result, TrainError};

/// A labelled point-cloud set, one split of it.
pub trait ClassSamples: Send + Sync {
    /// Clouds in the set.
    fn len(&self) -> usize;

    fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Class names; a class's id is its index.
    fn class_names(&self) -> &[String];

    fn class_count(&self) -> usize {
        self.class_names().len()
    }

    /// Cloud `i` (`i < len()`): its points (unit-sphere scale, as the readers normalise) and
    /// its class id. The same `i` gives the same cloud every time.
    fn cloud(&self, i: usize) -> Result<(Vec<[f32; 3]>, usize)>;
}

/// Clouds held in memory.
#[derive(Debug, Clone, PartialEq)]
pub struct InMemoryClouds {
    pub class_names: Vec<String>,
    /// `(points, class id)`.
    pub clouds: Vec<(Vec<[f32; 3]>, usize)>,
}

impl InMemoryClouds {
    /// The clouds, checking every class id.
    pub fn new(class_names: Vec<String>, clouds: Vec<(Vec<[f32; 3]>, usize)>) -> Result<Self> {
        if let Some((i, (_, c))) = clouds
            .iter()
            .enumerate()
            .find(|(_, (_, c))| *c >= class_names.len())
        {
            return Err(TrainError::Invalid(format!(
                "cloud {i} has class {c}; the set has {} classes",
                class_names.len()
            )));
        }
        Ok(InMemoryClouds {
            class_names,
            clouds,
        })
    }

    /// Every cloud of `source` read once (in parallel), so that epochs read memory instead of
    /// files: ModelNet40's 12,311 clouds of 1024 points take 150 MB.
    pub fn collect(source: &dyn ClassSamples) -> Result<Self> {
        let clouds = (0..source.len())
            .into_par_iter()
            .map(|i| source.cloud(i))
            .collect::<Result<Vec<_>>>()?;
        InMemoryClouds::new(source.class_names().to_vec(), clouds)
    }
}

impl ClassSamples for InMemoryClouds {
    fn len(&self) -> usize {
        self.clouds.len()
    }

    fn class_names(&self) -> &[String] {
        &self.class_names
    }

    fn cloud(&self, i: usize) -> Result<(Vec<[f32; 3]>, usize)> {
        self.clouds.get(i).cloned().ok_or_else(|| {
            TrainError::Invalid(format!("cloud {i} of a set of {}", self.clouds.len()))
        })
    }
}

/// Tags of the run's random streams (kept apart from each other and from the pose data's).
pub(crate) const ORDER_TAG: u64 = 0x434c_4f52; // "CLOR"
pub(crate) const AUGMENT_TAG: u64 = 0x434c_4147; // "CLAG"
pub(crate) const DEVICE_TAG: u64 = 0x434c_4456; // "CLDV"
pub(crate) const INIT_TAG: u64 = 0x434c_494e; // "CLIN"

/// The sub-streams of one cloud's augmentation: switching one on or off leaves the others'
/// draws unchanged.
#[repr(u64)]
enum Aug {
    Rotation = 1,
    Scale = 2,
    Shift = 3,
    Jitter = 4,
    Shuffle = 5,
}

fn rng(seed: u64, parts: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, parts))
}

/// The order epoch `epoch` visits `len` clouds in: a shuffle seeded by (seed, epoch).
pub fn epoch_order(len: usize, seed: u64, epoch: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..len).collect();
    order.shuffle(&mut rng(seed, &[ORDER_TAG, epoch as u64]));
    order
}

/// The training batches of an epoch's order: whole batches only (the last partial one is
/// dropped, as PointNet's and DGCNN's training loops do).
pub fn train_batches(order: &[usize], batch_size: usize) -> std::slice::ChunksExact<'_, usize> {
    order.chunks_exact(batch_size)
}

/// The seed of the augmentation of item `item` of batch `batch` of epoch `epoch`.
pub fn augment_seed(seed: u64, epoch: usize, batch: usize, item: usize) -> u64 {
    derive_seed(
        seed,
        &[AUGMENT_TAG, epoch as u64, batch as u64, item as u64],
    )
}

/// Augments one training cloud in place from `seed` (see [`augment_seed`]): rotation about the
/// up axis, per-axis scale and shift, clipped jitter, point shuffle, each where `aug` turns it
/// on.
pub fn augment(points: &mut [[f32; 3]], aug: &ClassifyAugmentConfig, seed: u64) {
    if aug.rotate_up {
        let angle: f64 =
            rng(seed, &[Aug::Rotation as u64]).random_range(0.0..std::f64::consts::TAU);
        rotate_about(points, aug.up_axis, angle);
    }
    if let Some([lo, hi]) = aug.scale {
        let mut r = rng(seed, &[Aug::Scale as u64]);
        let s: [f32; 3] =
            std::array::from_fn(|_| if lo < hi { r.random_range(lo..hi) } else { lo });
        for p in points.iter_mut() {
            for k in 0..3 {
                p[k] *= s[k];
            }
        }
    }
    if aug.shift > 0.0 {
        let mut r = rng(seed, &[Aug::Shift as u64]);
        let t: [f32; 3] = std::array::from_fn(|_| r.random_range(-aug.shift..aug.shift));
        for p in points.iter_mut() {
            for k in 0..3 {
                p[k] += t[k];
            }
        }
    }
    if aug.jitter_sigma > 0.0 {
        let mut r = rng(seed, &[Aug::Jitter as u64]);
        let normal = Normal::new(0.0f32, aug.jitter_sigma).expect("a positive sigma");
        for p in points.iter_mut() {
            for v in p.iter_mut() {
                *v += normal
                    .sample(&mut r)
                    .clamp(-aug.jitter_clip, aug.jitter_clip);
            }
        }
    }
    if aug.shuffle_points {
        points.shuffle(&mut rng(seed, &[Aug::Shuffle as u64]));
    }
}

/// Rotates `points` by `angle` (radians) about axis `up` (0 x, 1 y, 2 z), right-handed: for
/// `up = 1` this is PointNet's `rotate_point_cloud` matrix `[[c, 0, s], [0, 1, 0], [-s, 0, c]]`
/// applied to row vectors (`x' = c x - s z`, `z' = s x + c z`).
pub fn rotate_about(points: &mut [[f32; 3]], up: usize, angle: f64) {
    // (a, b) = the other two axes, in the cyclic order that makes the rotation right-handed
    // about `up` as PointNet's is about y: (z, x) for y, (x, y) for z, (y, z) for x.
    let (a, b) = ((up + 1) % 3, (up + 2) % 3);
    let (s, c) = angle.sin_cos();
    for p in points.iter_mut() {
        let (pa, pb) = (f64::from(p[a]), f64::from(p[b]));
        p[a] = (c * pa + s * pb) as f32;
        p[b] = (-s * pa + c * pb) as f32;
    }
}

/// A batch of clouds for the network.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudBatch {
    /// Channels-first `[B, 3, N]`, flat.
    pub points: Vec<f32>,
    pub labels: Vec<usize>,
    /// Points per cloud, N.
    pub n: usize,
}

impl CloudBatch {
    /// Packs clouds of `n` points each.
    pub fn new(clouds: &[Vec<[f32; 3]>], labels: Vec<usize>, n: usize) -> Self {
        assert_eq!(clouds.len(), labels.len(), "one label per cloud");
        let mut points = vec![0.0; clouds.len() * 3 * n];
        for (b, cloud) in clouds.iter().enumerate() {
            assert_eq!(
                cloud.len(),
                n,
                "cloud {b} has {} points, not {n}",
                cloud.len()
            );
            for (j, p) in cloud.iter().enumerate() {
                for k in 0..3 {
                    points[(b * 3 + k) * n + j] = p[k];
                }
            }
        }
        CloudBatch { points, labels, n }
    }

    pub fn len(&self) -> usize {
        self.labels.len()
    }

    pub fn is_empty(&self) -> bool {
        self.labels.is_empty()
    }

    /// The `[B, 3, N]` input tensor on `device`.
    pub fn tensor(&self, device: &Device) -> Tensor<3> {
        Tensor::from_data(
            TensorData::new(self.points.clone(), [self.len(), 3, self.n]),
            device,
        )
    }
}

/// The first `n` points of cloud `i` (the originals take the first 1024 of their 2048).
fn first_points(mut points: Vec<[f32; 3]>, n: usize, i: usize) -> Result<Vec<[f32; 3]>> {
    if points.len() < n {
        return Err(TrainError::Invalid(format!(
            "cloud {i} has {} points; the run takes {n} per cloud",
            points.len()
        )));
    }
    points.truncate(n);
    Ok(points)
}

/// How a batch's clouds are augmented: the config and the (seed, epoch, batch) coordinates.
#[derive(Debug, Clone, Copy)]
pub struct AugmentAt<'a> {
    pub config: &'a ClassifyAugmentConfig,
    pub seed: u64,
    pub epoch: usize,
    pub batch: usize,
}

/// Reads the clouds `ids` of `samples` (in parallel), keeps `n` points of each, augments them
/// when `augment` says so, and packs them.
pub fn load_batch(
    samples: &dyn ClassSamples,
    ids: &[usize],
    n: usize,
    augment_at: Option<AugmentAt<'_>>,
) -> Result<CloudBatch> {
    let loaded = ids
        .par_iter()
        .enumerate()
        .map(|(item, &i)| {
            let (points, label) = samples.cloud(i)?;
            let mut points = first_points(points, n, i)?;
            if let Some(at) = augment_at {
                augment(
                    &mut points,
                    at.config,
                    augment_seed(at.seed, at.epoch, at.batch, item),
                );
            }
            Ok((points, label))
        })
        .collect::<Result<Vec<_>>>()?;
    let (clouds, labels): (Vec<_>, Vec<_>) = loaded.into_iter().unzip();
    Ok(CloudBatch::new(&clouds, labels, n))
}
