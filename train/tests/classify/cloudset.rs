//! Training reads a `scenes` classification set: a tiny set written in the resampled layout
//! reads back through [`CloudSetSplit`] with its splits and classes, and a run trains on it.

use burn::prelude::*;
use pam_train::classify::synthetic::SHAPES;
use pam_train::classify::{ClassSamples, CloudSetSplit, SyntheticShapes, run_classify_training};
use scenes::clouds::{PointCloud, ResampledWriter, Split};
use scenes::glam::Vec3;

use crate::common::{lock_device_rng, tiny_pointnet};

/// 3 classes, 4 training and 2 test clouds each, 80 points per file.
fn write_set(root: &std::path::Path) {
    let names = SHAPES.iter().map(|s| s.to_string()).collect();
    let writer = ResampledWriter::new(root, names).unwrap();
    let mut items = Vec::new();
    for class in 0..3 {
        for n in 0..6u64 {
            let split = if n < 4 { Split::Train } else { Split::Test };
            let points = SyntheticShapes::shape(class, 80, 100 + 10 * class as u64 + n)
                .into_iter()
                .map(Vec3::from_array)
                .collect();
            let cloud = PointCloud::new(points, None).unwrap();
            let name = writer.item_name(class, n + 1);
            items.push(writer.write_item(class, split, &name, &cloud).unwrap());
        }
    }
    writer.finish(&items).unwrap();
}

#[test]
fn a_written_set_reads_back_by_split_and_trains() {
    let data = tempfile::tempdir().unwrap();
    write_set(data.path());
    let (train, test) = CloudSetSplit::open_train_test(data.path(), 64, 0, true).unwrap();
    assert_eq!((train.len(), test.len()), (12, 6));
    assert_eq!(train.class_names(), SHAPES.map(String::from).as_slice());
    let mut per_class = [0; 3];
    for i in 0..train.len() {
        let (points, class) = train.cloud(i).unwrap();
        assert_eq!(points.len(), 64, "the first 64 of 80");
        per_class[class] += 1;
        // Normalised to the unit sphere by the reader.
        let max = points
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0f32, f32::max);
        assert!(max <= 1.0 + 1e-5 && max > 0.5, "{max}");
    }
    assert_eq!(per_class, [4, 4, 4]);
    assert!(train.cloud(12).is_err());

    let _turn = lock_device_rng();
    let runs = tempfile::tempdir().unwrap();
    let summary = run_classify_training(
        &tiny_pointnet(1e-3).with_epochs(1),
        &train,
        &test,
        &runs.path().join("r"),
        false,
        &Device::flex(),
    )
    .unwrap();
    assert_eq!(summary.epochs.len(), 1);
    assert_eq!(summary.epochs[0].clouds, 12, "3 whole batches of 4");
}

#[test]
fn keeping_the_scale_reads_the_files_coordinates() {
    let data = tempfile::tempdir().unwrap();
    write_set(data.path());
    let (kept, _) = CloudSetSplit::open_train_test(data.path(), 80, 0, false).unwrap();
    let (normalised, _) = CloudSetSplit::open_train_test(data.path(), 80, 0, true).unwrap();
    let set = scenes::clouds::ClassCloudSet::open(data.path()).unwrap();
    let raw = scenes::clouds::CloudOptions {
        points: 80,
        normalize: false,
        ..Default::default()
    };
    let first_train = set.split_indices(Split::Train)[0];
    let file = set.load(first_train, &raw).unwrap();
    let (points, _) = kept.cloud(0).unwrap();
    let want: Vec<[f32; 3]> = file.points.iter().map(|p| p.to_array()).collect();
    assert_eq!(points, want, "the file's points, untouched");
    let (unit, _) = normalised.cloud(0).unwrap();
    assert_ne!(unit, want);
}
