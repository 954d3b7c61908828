//! torchvision's ColorJitter: identity at strength 0, factors in their ranges, and each
//! adjustment against values worked out by hand from torchvision's definitions.

use image::{Rgb, RgbImage};
use pam_train::data::ColorJitter;
use pam_train::data::jitter::{
    JitterOp, adjust_brightness, adjust_contrast, adjust_hue, adjust_saturation, grayscale,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_image(seed: u64) -> RgbImage {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    RgbImage::from_fn(23, 17, |_, _| {
        Rgb([rng.random(), rng.random(), rng.random()])
    })
}

fn one_pixel(rgb: [u8; 3]) -> RgbImage {
    RgbImage::from_pixel(1, 1, Rgb(rgb))
}

#[test]
fn strength_zero_is_the_identity() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for seed in 0..5 {
        let before = random_image(seed);
        let mut img = before.clone();
        ColorJitter::OFF.apply(&mut img, &mut rng);
        assert_eq!(img, before);
        let p = ColorJitter::OFF.draw(&mut rng);
        assert_eq!(
            (p.brightness, p.contrast, p.saturation, p.hue),
            (None, None, None, None)
        );
    }
    // A factor of 1 leaves 8-bit values as they are in the three blends.
    let before = random_image(9);
    for f in [adjust_brightness, adjust_contrast, adjust_saturation] {
        let mut img = before.clone();
        f(&mut img, 1.0);
        assert_eq!(img, before);
    }
}

#[test]
fn factors_stay_in_their_ranges_and_the_order_is_a_permutation() {
    let jitter = ColorJitter::default();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let (mut lo, mut hi) = (f32::MAX, f32::MIN);
    let mut orders = std::collections::HashSet::new();
    for _ in 0..2000 {
        let p = jitter.draw(&mut rng);
        for f in [p.brightness, p.contrast, p.saturation] {
            let f = f.unwrap();
            assert!((0.8..=1.2).contains(&f), "{f}");
            lo = lo.min(f);
            hi = hi.max(f);
        }
        let h = p.hue.unwrap();
        assert!((-0.05..=0.05).contains(&h), "{h}");
        let mut ops = p.order.to_vec();
        ops.sort_by_key(|o| *o as u8);
        assert_eq!(
            ops,
            [
                JitterOp::Brightness,
                JitterOp::Contrast,
                JitterOp::Saturation,
                JitterOp::Hue
            ]
        );
        orders.insert(p.order.map(|o| o as u8));
    }
    // The draws fill the range and every one of the 24 orders occurs.
    assert!(lo < 0.81 && hi > 1.19, "{lo}..{hi}");
    assert_eq!(orders.len(), 24);
    // A brightness above 1 cannot drive a factor below 0: torchvision's max(0, 1 - b).
    let strong = ColorJitter {
        brightness: 3.0,
        ..ColorJitter::OFF
    };
    for _ in 0..200 {
        let f = strong.draw(&mut rng).brightness.unwrap();
        assert!((0.0..=4.0).contains(&f));
    }
}

#[test]
fn jittered_grey_stays_within_the_brightness_and_contrast_bounds() {
    // A uniform grey of 100: brightness scales it into 80..=120; contrast and saturation
    // blend it with a grey level one below it (0.2989 + 0.587 + 0.114 = 0.9999, truncated)
    // and hue goes through 8 bits and back, so each of those three may lose one level to
    // truncation but never gains one: at least (100 - 3) * 0.8 = 77.6 -> 77, at most 120.
    let jitter = ColorJitter::default();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..200 {
        let mut img = RgbImage::from_pixel(4, 3, Rgb([100, 100, 100]));
        jitter.apply(&mut img, &mut rng);
        for p in img.pixels() {
            assert!(p.0.iter().all(|&c| (77..=120).contains(&c)), "{:?}", p.0);
            assert!(
                p.0[0] == p.0[1] && p.0[1] == p.0[2],
                "grey stays grey: {:?}",
                p.0
            );
        }
    }
}

#[test]
fn hue_shifts_of_pure_colours_by_hand() {
    // Red is h = 0; +0.05 turns gives h * 6 = 0.3 in sector 0: (v, t, p) with
    // t = 1 - (1 - 0.3) = 0.3, and 0.3 * 255 = 76.5 truncates to 76.
    let mut img = one_pixel([255, 0, 0]);
    adjust_hue(&mut img, 0.05);
    assert_eq!(img.get_pixel(0, 0).0, [255, 76, 0]);
    // -0.05 wraps to h = 0.95: sector 5 with f = 0.7: (v, p, q), q = 1 - 0.7.
    let mut img = one_pixel([255, 0, 0]);
    adjust_hue(&mut img, -0.05);
    assert_eq!(img.get_pixel(0, 0).0, [255, 0, 76]);
    // Green is h = 2/6; +0.05 gives h * 6 = 2.3, sector 2: (p, v, t) with t = 0.3.
    let mut img = one_pixel([0, 255, 0]);
    adjust_hue(&mut img, 0.05);
    assert_eq!(img.get_pixel(0, 0).0, [0, 255, 76]);
    // Half a turn takes red to cyan; grey has no hue to turn.
    let mut img = one_pixel([255, 0, 0]);
    adjust_hue(&mut img, 0.5);
    assert_eq!(img.get_pixel(0, 0).0, [0, 255, 255]);
    let mut img = one_pixel([90, 90, 90]);
    adjust_hue(&mut img, 0.3);
    assert_eq!(img.get_pixel(0, 0).0, [90, 90, 90]);
}

#[test]
fn brightness_contrast_and_saturation_by_hand() {
    // Brightness 1.1: 110, 220, and 275 clamped to 255.
    let mut img = one_pixel([100, 200, 250]);
    adjust_brightness(&mut img, 1.1);
    assert_eq!(img.get_pixel(0, 0).0, [110, 220, 255]);

    // Contrast 0.5 of black and (200, 200, 200): the grey levels are 0 and 199.98 -> 199,
    // the mean 99.5; 0.5 * 0 + 0.5 * 99.5 = 49.75 -> 49, 100 + 49.75 -> 149.
    let mut img = RgbImage::from_fn(2, 1, |u, _| Rgb([200 * u as u8; 3]));
    adjust_contrast(&mut img, 0.5);
    assert_eq!(img.get_pixel(0, 0).0, [49; 3]);
    assert_eq!(img.get_pixel(1, 0).0, [149; 3]);

    // Saturation of (200, 100, 0): grey 59.78 + 58.7 = 118.48 -> 118.
    assert_eq!(grayscale([200, 100, 0]), 118);
    let mut img = one_pixel([200, 100, 0]);
    adjust_saturation(&mut img, 0.5);
    assert_eq!(img.get_pixel(0, 0).0, [159, 109, 59]);
    let mut img = one_pixel([200, 100, 0]);
    adjust_saturation(&mut img, 0.0);
    assert_eq!(img.get_pixel(0, 0).0, [118; 3]);
    // 2: 400 - 118 -> 255, 200 - 118 = 82, -118 -> 0.
    let mut img = one_pixel([200, 100, 0]);
    adjust_saturation(&mut img, 2.0);
    assert_eq!(img.get_pixel(0, 0).0, [255, 82, 0]);
}
