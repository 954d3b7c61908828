//! The loader: the shuffled order whatever the thread count and timing, determinism, resuming
//! mid-epoch, the item index's drops, bounded prefetch and errors.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use image::{Rgb, RgbImage};
use pam_train::data::{
    Augmentation, CropRule, FrameBackgrounds, FrameList, FrameSource, InstanceInfo, Item, Loaded,
    Loader, LoaderOptions, Occlusion, Pastes, SampleOptions, sample_with,
};
use pam_train::{Result, TrainError};
use scenes::AnnotatedFrame;

use crate::fixtures::{Cube, bits, cube_frame, table, two_cube_frames};

/// Six frames of two cubes (items 0..12), then a frame holding a cube of object 3 (not in
/// the table) and a cube of object 1 so far away that it covers a handful of pixels.
fn frames() -> FrameList {
    let mut list = two_cube_frames(6);
    list.frames.push(cube_frame(
        "frame6",
        &[
            Cube {
                obj_id: 3,
                angle_deg: 0.0,
                t_mm: [0.0, 0.0, 500.0],
            },
            Cube {
                obj_id: 1,
                angle_deg: 0.0,
                t_mm: [400.0, 0.0, 5000.0],
            },
        ],
    ));
    list
}

/// A source that counts its reads, can be slow in an order that differs from the frames'
/// (so workers finish out of order), can fail on one frame, and can hide its pixel counts.
struct Probe {
    inner: FrameList,
    reads: AtomicUsize,
    slow: bool,
    fail_at: Option<usize>,
    unknown_counts: bool,
}

impl Probe {
    fn new(inner: FrameList) -> Probe {
        Probe {
            inner,
            reads: AtomicUsize::new(0),
            slow: false,
            fail_at: None,
            unknown_counts: false,
        }
    }
}

impl FrameSource for Probe {
    fn name(&self) -> &str {
        "probe"
    }
    fn len(&self) -> usize {
        self.inner.len()
    }
    fn frame(&self, i: usize) -> Result<AnnotatedFrame> {
        self.reads.fetch_add(1, Ordering::SeqCst);
        if self.slow {
            std::thread::sleep(Duration::from_millis(((i * 7) % 5) as u64 * 4));
        }
        if self.fail_at == Some(i) {
            return Err(TrainError::Scenes(scenes::Error::format(
                format!("probe/rgb/{i:06}.png"),
                "image",
                "truncated PNG",
            )));
        }
        self.inner.frame(i)
    }
    fn instances(&self, i: usize) -> Result<Vec<InstanceInfo>> {
        if !self.unknown_counts {
            return self.inner.instances(i);
        }
        Ok(self.inner.frames[i]
            .objects
            .iter()
            .map(|o| InstanceInfo {
                obj_id: o.obj_id,
                max_valid_depth_px: None,
            })
            .collect())
    }
}

fn sample_options() -> SampleOptions {
    SampleOptions {
        crop_scale: 1.0,
        num_points: 60,
        num_model_points: 80,
        crop: CropRule::Mask,
        min_valid_depth_px: 50,
        augment: Augmentation {
            color_jitter: Some(Default::default()),
            translation_noise_m: 0.03,
            ..Augmentation::off()
        },
    }
}

fn loader(source: Arc<dyn FrameSource>, workers: usize, prefetch: usize) -> Loader {
    Loader::new(
        source,
        table(),
        sample_options(),
        Pastes::none(),
        LoaderOptions {
            seed: 21,
            shuffle: true,
            workers,
            prefetch,
        },
    )
    .unwrap()
}

fn collect(epoch: pam_train::data::Epoch) -> Vec<Loaded> {
    epoch.map(|r| r.unwrap()).collect()
}

fn same(a: &[Loaded], b: &[Loaded]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.epoch, x.position, x.item), (y.epoch, y.position, y.item));
        assert!(
            bits(&x.sample) == bits(&y.sample),
            "position {}",
            x.position
        );
    }
}

#[test]
fn the_index_drops_other_objects_and_instances_with_too_few_pixels() {
    let l = loader(Arc::new(frames()), 0, 1);
    let index = l.index();
    assert_eq!(index.other_objects, 1);
    assert_eq!(index.too_few_pixels, 1);
    let expected: Vec<Item> = (0..6)
        .flat_map(|frame| (0..2).map(move |instance| Item { frame, instance }))
        .collect();
    assert_eq!(index.items, expected);
    // The far cube really is too small: a handful of pixels.
    let far = &frames().frames[6].objects[1].mask_visib;
    let n = far.pixels().filter(|p| p[0] != 0).count();
    assert!(n > 0 && n <= 50, "{n} pixels");

    // A source that cannot count before reading: the instance is indexed, then skipped.
    let mut probe = Probe::new(frames());
    probe.unknown_counts = true;
    let l = loader(Arc::new(probe), 2, 4);
    assert_eq!((l.index().too_few_pixels, l.len()), (0, 13));
    let mut epoch = l.epoch(0);
    let delivered: Vec<Loaded> = epoch.by_ref().map(|r| r.unwrap()).collect();
    assert_eq!(delivered.len(), 12);
    assert_eq!(epoch.skipped(), 1);
    let skipped = Item {
        frame: 6,
        instance: 1,
    };
    assert!(delivered.iter().all(|d| d.item != skipped));
}

#[test]
fn samples_come_in_the_shuffled_order_whatever_the_workers() {
    let sequential = loader(Arc::new(frames()), 0, 1);
    let mut probe = Probe::new(frames());
    probe.slow = true;
    let parallel = loader(Arc::new(probe), 4, 5);

    let order = sequential.order(0);
    assert_eq!(order, parallel.order(0));
    let mut sorted = order.clone();
    sorted.sort();
    assert_eq!(sorted, sequential.index().items);
    assert_ne!(order, sequential.index().items, "shuffled");
    assert_ne!(order, sequential.order(1), "a new shuffle each epoch");

    let a = collect(sequential.epoch(0));
    let b = collect(parallel.epoch(0));
    let delivered: Vec<Item> = a.iter().map(|l| l.item).collect();
    assert_eq!(delivered, order);
    assert_eq!(
        a.iter().map(|l| l.position).collect::<Vec<_>>(),
        (0..12).collect::<Vec<_>>()
    );
    for l in &a {
        assert_eq!(l.sample.source.frame, format!("frame{}", l.item.frame));
        assert_eq!(l.sample.source.instance, l.item.instance);
        assert_eq!(l.sample.obj_id, l.item.instance as u32 + 1);
    }
    same(&a, &b);

    // Another run seed: another order and other samples.
    let other = Loader::new(
        Arc::new(frames()),
        table(),
        sample_options(),
        Pastes::none(),
        LoaderOptions {
            seed: 22,
            workers: 0,
            ..LoaderOptions::default()
        },
    )
    .unwrap();
    assert_ne!(other.order(0), order);
    let c = collect(other.epoch(0));
    let first = &a[0];
    let same_item = c.iter().find(|l| l.item == first.item).unwrap();
    assert_ne!(bits(&same_item.sample), bits(&first.sample));

    // Without shuffling, index order.
    let ordered = Loader::new(
        Arc::new(frames()),
        table(),
        sample_options(),
        Pastes::none(),
        LoaderOptions {
            shuffle: false,
            workers: 0,
            ..LoaderOptions::default()
        },
    )
    .unwrap();
    assert_eq!(ordered.order(3), ordered.index().items);
}

#[test]
fn resuming_mid_epoch_gives_the_rest_of_the_epoch() {
    let l = loader(Arc::new(frames()), 3, 2);
    let whole = collect(l.epoch(2));
    for start in [0, 1, 5, 11, 12, 40] {
        let rest = collect(l.epoch_from(2, start));
        let expected: Vec<Loaded> = whole
            .iter()
            .filter(|s| s.position >= start)
            .cloned()
            .collect();
        same(&rest, &expected);
    }
    // Resuming after the last delivered sample, as a training loop does.
    let mut epoch = l.epoch(2);
    let third = epoch.nth(2).unwrap().unwrap();
    drop(epoch);
    let rest = collect(l.epoch_from(2, third.position + 1));
    same(&rest, &whole[3..]);
}

/// Uniformly coloured frames of the fixtures' size, for backgrounds.
fn walls() -> FrameList {
    let mut list = two_cube_frames(3);
    for (i, f) in list.frames.iter_mut().enumerate() {
        f.rgb = RgbImage::from_pixel(f.rgb.width(), f.rgb.height(), Rgb([30 * i as u8, 90, 200]));
    }
    list
}

#[test]
fn full_augmentation_gives_the_same_bytes_with_1_and_4_threads() {
    let source: Arc<dyn FrameSource> = Arc::new(frames());
    let pastes = Pastes {
        backgrounds: Some(Arc::new(FrameBackgrounds(Arc::new(walls())))),
        occluders: Some(Arc::new(two_cube_frames(4))),
    };
    let mut options = sample_options();
    options.augment = Augmentation {
        pixel_noise_sigma: 7.0,
        background: true,
        occlusion: Some(Occlusion {
            min_remaining_px: 200,
            ..Occlusion::default()
        }),
        ..options.augment
    };
    let make = |workers, seed| {
        Loader::new(
            Arc::clone(&source),
            table(),
            options,
            pastes.clone(),
            LoaderOptions {
                seed,
                shuffle: true,
                workers,
                prefetch: 6,
            },
        )
        .unwrap()
    };
    let one = collect(make(1, 5).epoch(1));
    let four = collect(make(4, 5).epoch(1));
    assert_eq!(one.len(), 12);
    same(&one, &four);
    let other = collect(make(4, 6).epoch(1));
    assert!(
        one.iter()
            .all(|a| other.iter().all(|b| bits(&a.sample) != bits(&b.sample)))
    );

    // The sample function itself, inside rayon pools of 1 and 4 threads.
    let frame = frames().frames[2].clone();
    let build = |threads: usize, seed: u64| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            sample_with(&frame, 1, &table(), &options, &pastes, seed)
                .unwrap()
                .unwrap()
        })
    };
    assert_eq!(bits(&build(1, 77)), bits(&build(4, 77)));
    assert_ne!(bits(&build(1, 77)), bits(&build(1, 78)));
}

#[test]
fn prefetch_is_bounded() {
    let probe = Arc::new(Probe::new(frames()));
    let l = loader(Arc::clone(&probe) as Arc<dyn FrameSource>, 2, 3);
    probe.reads.store(0, Ordering::SeqCst);
    let mut epoch = l.epoch(0);
    epoch.next().unwrap().unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let ahead = probe.reads.load(Ordering::SeqCst);
    assert!(
        (1..=3).contains(&ahead),
        "{ahead} frames read after one sample"
    );
    let rest = epoch.by_ref().count();
    assert_eq!(rest, 11);
    assert_eq!(probe.reads.load(Ordering::SeqCst), 12);
}

#[test]
fn an_unreadable_frame_stops_the_epoch_naming_the_file() {
    let mut probe = Probe::new(frames());
    probe.fail_at = Some(3);
    let l = loader(Arc::new(probe), 2, 4);
    let order = l.order(0);
    let first_bad = order.iter().position(|i| i.frame == 3).unwrap();
    let mut epoch = l.epoch(0);
    for position in 0..first_bad {
        assert_eq!(epoch.next().unwrap().unwrap().position, position);
    }
    let err = epoch.next().unwrap().unwrap_err().to_string();
    assert!(
        err.contains("probe/rgb/000003.png") && err.contains("truncated"),
        "{err}"
    );
    assert!(epoch.next().is_none(), "the epoch stops at an error");
}

#[test]
fn bad_loader_settings_are_refused() {
    let mut options = sample_options();
    options.augment.occlusion = Some(Occlusion::default());
    let err = Loader::new(
        Arc::new(frames()),
        table(),
        options,
        Pastes::none(),
        LoaderOptions::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(err.contains("occluder"), "{err}");
    let mut options = sample_options();
    options.num_model_points = 5000;
    let err = Loader::new(
        Arc::new(frames()),
        table(),
        options,
        Pastes::none(),
        LoaderOptions::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        err.contains("num_model_points") && err.contains("1024"),
        "{err}"
    );
}
