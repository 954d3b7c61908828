//! The loader: epochs of training samples, built in parallel and delivered in a seeded
//! shuffled order, with bounded prefetch, resumable at any position.
//!
//! An epoch is a shuffle of the item index drawn from (run seed, epoch). The sample at
//! position `p` is built from its own seed (run seed, epoch, `p`), so what the training loop
//! receives does not depend on the number of worker threads, on timing, or on where the
//! epoch was started: [`Loader::epoch_from`] continues a killed run exactly. At most
//! `prefetch` samples are built ahead of the consumer; frames are read by the worker that
//! builds the sample and dropped with it, nothing is cached.
//!
//! Errors: an instance that gives no sample ([`Skip`]) is logged as a warning, counted, and
//! passed over. An error that is not about one instance (a frame, background or occluder
//! that cannot be read, naming the file; a worker's panic) is delivered in that position as
//! `Err`, and the epoch stops there: a training run should not go on over a damaged dataset.

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::index::{Item, ItemIndex};
use super::objects::ObjectTable;
use super::options::SampleOptions;
use super::paste::Pastes;
use super::sample::{PoseSample, Sampled, Skip, sample_with};
use super::seeds::{SAMPLE_TAG, SHUFFLE_TAG, derive_seed};
use super::source::FrameSource;
use crate::error::{Result, TrainError};

/// How the loader orders and builds samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoaderOptions {
    /// The run's seed: the shuffles and every sample's randomness derive from it.
    pub seed: u64,
    /// Shuffle each epoch (training); off, items come in index order (validation).
    pub shuffle: bool,
    /// Worker threads building samples; 0 builds each sample on the consumer's thread when
    /// it is asked for.
    pub workers: usize,
    /// Samples built or being built ahead of the consumer, at most (at least 1).
    pub prefetch: usize,
}

impl Default for LoaderOptions {
    fn default() -> Self {
        LoaderOptions {
            seed: 0,
            shuffle: true,
            workers: 2,
            prefetch: 8,
        }
    }
}

/// What the workers share.
struct Shared {
    source: Arc<dyn FrameSource>,
    objects: Arc<ObjectTable>,
    options: SampleOptions,
    pastes: Pastes,
    seed: u64,
}

impl Shared {
    /// The sample at `position` of `epoch`, whose item is `item`.
    fn build(&self, epoch: u64, position: usize, item: Item) -> Result<Sampled> {
        let frame = self.source.frame(item.frame)?;
        let seed = derive_seed(self.seed, &[SAMPLE_TAG, epoch, position as u64]);
        sample_with(
            &frame,
            item.instance,
            &self.objects,
            &self.options,
            &self.pastes,
            seed,
        )
    }
}

/// Training samples of one source, epoch after epoch.
pub struct Loader {
    shared: Arc<Shared>,
    index: ItemIndex,
    options: LoaderOptions,
    pool: Option<Arc<rayon::ThreadPool>>,
}

/// One delivered sample and where it stands in its epoch.
#[derive(Debug, Clone, PartialEq)]
pub struct Loaded {
    pub epoch: u64,
    /// Position in the epoch's order: `epoch_from(epoch, position + 1)` continues after it.
    pub position: usize,
    pub item: Item,
    pub sample: PoseSample,
}

impl Loader {
    /// A loader of `source`'s instances of `objects`. Builds the item index (annotations
    /// only, see [`ItemIndex::build`]) and checks the options, including that the pasting
    /// augmentations they ask for have sources in `pastes`.
    pub fn new(
        source: Arc<dyn FrameSource>,
        objects: Arc<ObjectTable>,
        sample_options: SampleOptions,
        pastes: Pastes,
        options: LoaderOptions,
    ) -> Result<Loader> {
        sample_options.validate()?;
        let aug = &sample_options.augment;
        if aug.background && pastes.backgrounds.is_none() {
            return Err(TrainError::Invalid(
                "sample options: augment.background is on, but no background source was given"
                    .into(),
            ));
        }
        if aug.occlusion.is_some() && pastes.occluders.is_none() {
            return Err(TrainError::Invalid(
                "sample options: augment.occlusion is on, but no occluder source was given".into(),
            ));
        }
        if sample_options.num_model_points > objects.pool_size() {
            return Err(TrainError::Invalid(format!(
                "sample options: num_model_points: {} asked for, but the objects' pools hold {}",
                sample_options.num_model_points,
                objects.pool_size()
            )));
        }
        if options.prefetch == 0 {
            return Err(TrainError::Invalid(
                "loader options: prefetch: expected at least 1, found 0".into(),
            ));
        }
        let index = ItemIndex::build(source.as_ref(), &objects, sample_options.min_valid_depth_px)?;
        tracing::info!(
            source = source.name(),
            items = index.len(),
            other_objects = index.other_objects,
            too_few_pixels = index.too_few_pixels,
            "training items indexed"
        );
        let pool = if options.workers > 0 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(options.workers)
                .thread_name(|i| format!("pam-data-{i}"))
                .build()
                .map_err(|e| TrainError::Invalid(format!("loader worker threads: {e}")))?;
            Some(Arc::new(pool))
        } else {
            None
        };
        Ok(Loader {
            shared: Arc::new(Shared {
                source,
                objects,
                options: sample_options,
                pastes,
                seed: options.seed,
            }),
            index,
            options,
            pool,
        })
    }

    /// Items per epoch (before skips).
    pub fn len(&self) -> usize {
        self.index.len()
    }

    pub fn is_empty(&self) -> bool {
        self.index.is_empty()
    }

    pub fn index(&self) -> &ItemIndex {
        &self.index
    }

    pub fn options(&self) -> &LoaderOptions {
        &self.options
    }

    /// The items of `epoch` in delivery order.
    pub fn order(&self, epoch: u64) -> Vec<Item> {
        let mut items = self.index.items.clone();
        if self.options.shuffle {
            let seed = derive_seed(self.options.seed, &[SHUFFLE_TAG, epoch]);
            items.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        }
        items
    }

    /// The samples of `epoch`, from its start.
    pub fn epoch(&self, epoch: u64) -> Epoch {
        self.epoch_from(epoch, 0)
    }

    /// The samples of `epoch` from `position` on (a position past the end gives none): the
    /// same samples as [`Loader::epoch`] gives from there.
    pub fn epoch_from(&self, epoch: u64, position: usize) -> Epoch {
        let order = self.order(epoch);
        let (tx, rx) = channel();
        let start = position.min(order.len());
        Epoch {
            shared: Arc::clone(&self.shared),
            pool: self.pool.clone(),
            order: Arc::new(order),
            epoch,
            next: start,
            spawned: start,
            prefetch: self.options.prefetch,
            ready: BTreeMap::new(),
            tx,
            rx,
            cancelled: Arc::new(AtomicBool::new(false)),
            skipped: 0,
            stopped: false,
        }
    }
}

type Built = (usize, Result<Sampled>);

/// The samples of one epoch, in its order; see the module documentation for errors.
pub struct Epoch {
    shared: Arc<Shared>,
    pool: Option<Arc<rayon::ThreadPool>>,
    order: Arc<Vec<Item>>,
    epoch: u64,
    /// The next position to deliver.
    next: usize,
    /// Positions `next..spawned` are being built or wait in `ready`.
    spawned: usize,
    prefetch: usize,
    ready: BTreeMap<usize, Result<Sampled>>,
    tx: Sender<Built>,
    rx: Receiver<Built>,
    cancelled: Arc<AtomicBool>,
    skipped: usize,
    stopped: bool,
}

impl Epoch {
    /// The next position to be delivered or skipped.
    pub fn position(&self) -> usize {
        self.next
    }

    /// Items in this epoch's order (all positions).
    pub fn len(&self) -> usize {
        self.order.len()
    }

    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Instances skipped so far in this epoch.
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// Starts building positions up to `next + prefetch` on the worker pool.
    fn fill(&mut self, pool: &rayon::ThreadPool) {
        let end = self.order.len().min(self.next + self.prefetch);
        while self.spawned < end {
            let position = self.spawned;
            let (shared, order, tx) = (
                Arc::clone(&self.shared),
                Arc::clone(&self.order),
                self.tx.clone(),
            );
            let (cancelled, epoch) = (Arc::clone(&self.cancelled), self.epoch);
            pool.spawn(move || {
                if cancelled.load(Ordering::Relaxed) {
                    return;
                }
                let item = order[position];
                let built = catch_unwind(AssertUnwindSafe(|| shared.build(epoch, position, item)))
                    .unwrap_or_else(|panic| Err(panicked(&shared, item, panic)));
                // The receiver is gone when the epoch was dropped: nothing to deliver to.
                let _ = tx.send((position, built));
            });
            self.spawned += 1;
        }
    }

    /// The outcome at position `next`, built here or waited for.
    fn take_next(&mut self) -> Result<Sampled> {
        let position = self.next;
        let Some(pool) = self.pool.clone() else {
            return self
                .shared
                .build(self.epoch, position, self.order[position]);
        };
        self.fill(&pool);
        loop {
            if let Some(built) = self.ready.remove(&position) {
                return built;
            }
            match self.rx.recv() {
                Ok((p, built)) => {
                    self.ready.insert(p, built);
                }
                // Unreachable while `self.tx` lives; kept as an error rather than a panic.
                Err(_) => {
                    return Err(TrainError::Invalid(
                        "the loader's workers stopped without delivering".into(),
                    ));
                }
            }
        }
    }
}

/// The error for a worker that panicked while building `item`.
fn panicked(shared: &Shared, item: Item, panic: Box<dyn std::any::Any + Send>) -> TrainError {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    TrainError::Invalid(format!(
        "{}: building the sample of frame {}, instance {} panicked: {what}",
        shared.source.name(),
        item.frame,
        item.instance
    ))
}

impl Iterator for Epoch {
    type Item = Result<Loaded>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.stopped && self.next < self.order.len() {
            let position = self.next;
            let item = self.order[position];
            let outcome = self.take_next();
            self.next += 1;
            match outcome {
                Ok(Ok(sample)) => {
                    return Some(Ok(Loaded {
                        epoch: self.epoch,
                        position,
                        item,
                        sample,
                    }));
                }
                Ok(Err(skip)) => {
                    self.skipped += 1;
                    warn_skip(self.shared.source.name(), item, &skip);
                }
                Err(e) => {
                    self.stopped = true;
                    return Some(Err(e));
                }
            }
        }
        None
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        if self.stopped {
            return (0, Some(0));
        }
        (0, Some(self.order.len() - self.next))
    }
}

fn warn_skip(source: &str, item: Item, skip: &Skip) {
    tracing::warn!(
        source,
        frame = item.frame,
        instance = item.instance,
        "instance skipped: {skip}"
    );
}

impl Drop for Epoch {
    /// Samples queued but not started are abandoned; those being built finish and are
    /// dropped.
    fn drop(&mut self) {
        self.cancelled.store(true, Ordering::Relaxed);
    }
}
