//! Augmentation and epoch order: deterministic in their seeds, and in the ranges the originals
//! draw from.

use pam_train::classify::ClassifyAugmentConfig;
use pam_train::classify::SyntheticShapes;
use pam_train::classify::data::{
    AugmentAt, augment, augment_seed, epoch_order, load_batch, rotate_about, train_batches,
};

fn cloud() -> Vec<[f32; 3]> {
    SyntheticShapes::shape(1, 200, 5)
}

fn norm(p: [f32; 3]) -> f32 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

#[test]
fn the_same_coordinates_give_the_same_cloud_and_others_do_not() {
    let aug = ClassifyAugmentConfig::pointnet();
    let run = |seed| {
        let mut c = cloud();
        augment(&mut c, &aug, seed);
        c
    };
    let base = augment_seed(7, 3, 2, 1);
    assert_eq!(run(base), run(augment_seed(7, 3, 2, 1)));
    for other in [
        augment_seed(8, 3, 2, 1),
        augment_seed(7, 4, 2, 1),
        augment_seed(7, 3, 1, 1),
        augment_seed(7, 3, 2, 0),
    ] {
        assert_ne!(run(base), run(other));
    }
}

#[test]
fn a_quarter_turn_about_y_is_pointnets_matrix() {
    // PointNet: p @ [[c, 0, s], [0, 1, 0], [-s, 0, c]]; at 90 degrees x -> z and z -> -x.
    let mut p = vec![[1.0f32, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 2.0, 0.0]];
    rotate_about(&mut p, 1, std::f64::consts::FRAC_PI_2);
    let expected = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
    for (got, want) in p.iter().zip(expected) {
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-6, "{got:?} vs {want:?}");
        }
    }
}

#[test]
fn rotation_keeps_norms_and_the_up_coordinate() {
    let aug = ClassifyAugmentConfig::new().with_rotate_up(true);
    let before = cloud();
    let mut after = before.clone();
    augment(&mut after, &aug, 11);
    assert_ne!(before, after);
    for (a, b) in before.iter().zip(&after) {
        assert!((norm(*a) - norm(*b)).abs() < 1e-5);
        assert_eq!(a[1], b[1], "y is the up axis");
    }
    // About z instead: z stays.
    let mut about_z = before.clone();
    augment(&mut about_z, &aug.clone().with_up_axis(2), 11);
    for (a, b) in before.iter().zip(&about_z) {
        assert_eq!(a[2], b[2]);
        assert!((norm(*a) - norm(*b)).abs() < 1e-5);
    }
}

#[test]
fn jitter_is_clipped_and_has_the_asked_spread() {
    // sigma 1 with clip 0.05: nearly every draw is clipped.
    let clipped = ClassifyAugmentConfig::new()
        .with_jitter_sigma(1.0)
        .with_jitter_clip(0.05);
    let before = cloud();
    let mut after = before.clone();
    augment(&mut after, &clipped, 3);
    let moves: Vec<f32> = before
        .iter()
        .zip(&after)
        .flat_map(|(a, b)| (0..3).map(move |k| b[k] - a[k]))
        .collect();
    assert!(
        moves.iter().all(|m| m.abs() <= 0.05 + 1e-6),
        "a move beyond the clip"
    );
    let at_clip = moves.iter().filter(|m| m.abs() > 0.0499).count();
    assert!(
        at_clip > moves.len() * 9 / 10,
        "{at_clip} of {} at the clip",
        moves.len()
    );
    // sigma 0.01: the standard deviation of the moves is about 0.01 (600 draws).
    let mut small = before.clone();
    augment(
        &mut small,
        &ClassifyAugmentConfig::new().with_jitter_sigma(0.01),
        3,
    );
    let d: Vec<f64> = before
        .iter()
        .zip(&small)
        .flat_map(|(a, b)| (0..3).map(move |k| f64::from(b[k] - a[k])))
        .collect();
    let sd = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
    assert!((0.008..0.012).contains(&sd), "{sd}");
}

#[test]
fn scale_and_shift_are_one_draw_per_axis_in_dgcnns_ranges() {
    let before = cloud();
    for seed in 0..20 {
        let mut scaled = before.clone();
        augment(
            &mut scaled,
            &ClassifyAugmentConfig::new().with_scale(Some([2.0 / 3.0, 1.5])),
            seed,
        );
        let mut shifted = before.clone();
        augment(
            &mut shifted,
            &ClassifyAugmentConfig::new().with_shift(0.2),
            seed,
        );
        for k in 0..3 {
            let i = before.iter().position(|p| p[k].abs() > 0.1).unwrap();
            let s = scaled[i][k] / before[i][k];
            assert!((2.0 / 3.0..=1.5).contains(&s), "scale {s}");
            let t = shifted[0][k] - before[0][k];
            assert!((-0.2..=0.2).contains(&t), "shift {t}");
            for ((b, sc), sh) in before.iter().zip(&scaled).zip(&shifted) {
                assert!((sc[k] - b[k] * s).abs() < 1e-5);
                assert!((sh[k] - b[k] - t).abs() < 1e-5);
            }
        }
    }
}

#[test]
fn shuffling_permutes_the_points() {
    let before = cloud();
    let mut after = before.clone();
    augment(
        &mut after,
        &ClassifyAugmentConfig::new().with_shuffle_points(true),
        9,
    );
    assert_ne!(before, after);
    let key = |c: &[[f32; 3]]| {
        let mut v: Vec<[u32; 3]> = c.iter().map(|p| p.map(f32::to_bits)).collect();
        v.sort();
        v
    };
    assert_eq!(key(&before), key(&after));
}

#[test]
fn epochs_shuffle_and_drop_the_last_partial_batch() {
    let a = epoch_order(10, 1, 1);
    let mut sorted = a.clone();
    sorted.sort();
    assert_eq!(sorted, (0..10).collect::<Vec<_>>());
    assert_eq!(a, epoch_order(10, 1, 1));
    assert_ne!(a, epoch_order(10, 1, 2));
    assert_ne!(a, epoch_order(10, 2, 1));
    let batches: Vec<&[usize]> = train_batches(&a, 4).collect();
    assert_eq!(batches.len(), 2, "10 clouds in batches of 4: 2 whole ones");
    assert_eq!(batches.concat(), a[..8].to_vec());
}

#[test]
fn batches_are_channels_first_and_thread_independent() {
    let set = SyntheticShapes {
        per_class: 2,
        points: 16,
        seed: 4,
    }
    .build();
    let aug = ClassifyAugmentConfig::dgcnn();
    let at = AugmentAt {
        config: &aug,
        seed: 3,
        epoch: 2,
        batch: 1,
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b1 = one.install(|| load_batch(&set, &[4, 1, 2], 8, Some(at)).unwrap());
    let b2 = load_batch(&set, &[4, 1, 2], 8, Some(at)).unwrap();
    assert_eq!(b1, b2);
    assert_eq!(b1.labels, vec![1, 1, 2]);
    // Without augmentation: cloud 1's first 8 points, x then y then z rows.
    let plain = load_batch(&set, &[1], 8, None).unwrap();
    let points = &set.clouds[1].0;
    for (j, p) in points.iter().take(8).enumerate() {
        for (k, &v) in p.iter().enumerate() {
            assert_eq!(plain.points[k * 8 + j], v);
        }
    }
    assert!(load_batch(&set, &[0], 17, None).is_err(), "17 of 16 points");
}
