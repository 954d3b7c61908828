//! The pasting augmentations and the pixel noise, on hand-built frames: which pixels change,
//! to what, and what the point sampling sees afterwards.

use std::sync::Arc;

use image::{Rgb, RgbImage};
use pam_infer::pipeline::{PixelBox, densefusion_crop};
use pam_train::Result;
use pam_train::data::{
    Augmentation, BackgroundSource, CropRule, FrameList, ImageFolder, Occlusion, Pastes,
    PoseSample, SampleOptions, sample, sample_with,
};

use crate::fixtures::{self, Cube, K, ONE, cube_frame, table};

const MEAN: [f64; 3] = [0.485, 0.456, 0.406];
const STD: [f64; 3] = [0.229, 0.224, 0.225];

fn options(augment: Augmentation) -> SampleOptions {
    SampleOptions {
        crop_scale: 1.0,
        num_points: 100,
        num_model_points: 100,
        crop: CropRule::Mask,
        min_valid_depth_px: 50,
        augment,
    }
}

/// The 0-255 colour of crop pixel (u, v) (frame coordinates) read back from the image.
fn colour_at(s: &PoseSample, u: u32, v: u32) -> [f64; 3] {
    let plane = s.crop.area();
    let i = ((v - s.crop.rmin) * s.crop.width() + (u - s.crop.cmin)) as usize;
    [0, 1, 2].map(|c| f64::from(s.image[c * plane + i]) * STD[c] + MEAN[c])
}

fn assert_colour(s: &PoseSample, u: u32, v: u32, expected: [u8; 3]) {
    let got = colour_at(s, u, v);
    for c in 0..3 {
        assert!(
            (got[c] - f64::from(expected[c])).abs() < 1e-3,
            "pixel ({u}, {v}): {got:?}, expected {expected:?}"
        );
    }
}

/// One uniform image, for backgrounds whose every pixel is known.
struct Flat([u8; 3]);

impl BackgroundSource for Flat {
    fn name(&self) -> &str {
        "flat"
    }
    fn len(&self) -> usize {
        1
    }
    fn image(&self, _: usize) -> Result<RgbImage> {
        Ok(RgbImage::from_pixel(K.width, K.height, Rgb(self.0)))
    }
}

#[test]
fn background_replaces_the_pixels_of_no_object_only() {
    // ONE, and a second cube whose left part lies inside ONE's crop (columns 69..109).
    let second = Cube {
        obj_id: 2,
        angle_deg: 0.0,
        t_mm: [72.0, -10.0, 500.0],
    };
    let frame = cube_frame("two", &[ONE, second]);
    let pastes = Pastes {
        backgrounds: Some(Arc::new(Flat([7, 8, 9]))),
        occluders: None,
    };
    let augment = Augmentation {
        background: true,
        ..Augmentation::off()
    };
    let s = sample_with(&frame, 0, &table(), &options(augment), &pastes, 5)
        .unwrap()
        .unwrap();
    let (mut objects, mut background) = (0, 0);
    for v in s.crop.rmin..s.crop.rmax {
        for u in s.crop.cmin..s.crop.cmax {
            let on_object = frame
                .objects
                .iter()
                .any(|o| o.mask_visib.get_pixel(u, v)[0] != 0);
            if on_object {
                objects += 1;
                assert_colour(&s, u, v, fixtures::colour(u, v));
            } else {
                background += 1;
                assert_colour(&s, u, v, [7, 8, 9]);
            }
        }
    }
    assert!(frame.objects[1].mask_visib.get_pixel(s.crop.cmax - 1, 56)[0] != 0);
    assert!(objects > 600 && background > 300, "{objects} {background}");
}

#[test]
fn background_folder_images_are_listed_and_windowed() {
    let dir = tempfile::tempdir().unwrap();
    // Colour (x mod 256, y mod 256, 77): a window's offset can be read back from any pixel.
    let big = RgbImage::from_fn(300, 200, |x, y| Rgb([(x % 256) as u8, y as u8, 77]));
    big.save(dir.path().join("b_big.png")).unwrap();
    std::fs::write(dir.path().join("notes.txt"), "not an image").unwrap();
    let folder = ImageFolder::open(dir.path()).unwrap();
    assert_eq!(folder.len(), 1);

    let frame = cube_frame("one", &[ONE]);
    let pastes = Pastes {
        backgrounds: Some(Arc::new(folder)),
        occluders: None,
    };
    let augment = Augmentation {
        background: true,
        ..Augmentation::off()
    };
    let mut offsets = std::collections::HashSet::new();
    for seed in 0..4 {
        let s = sample_with(&frame, 0, &table(), &options(augment), &pastes, seed)
            .unwrap()
            .unwrap();
        let mut offset = None;
        for v in s.crop.rmin..s.crop.rmax {
            for u in s.crop.cmin..s.crop.cmax {
                if frame.objects[0].mask_visib.get_pixel(u, v)[0] != 0 {
                    continue;
                }
                let c = colour_at(&s, u, v).map(|x| x.round() as i64);
                assert_eq!(c[2], 77);
                let o = (c[0] - i64::from(u), c[1] - i64::from(v));
                assert!(o.0 >= 0 && o.0 <= 300 - 160 && o.1 >= 0 && o.1 <= 200 - 120);
                assert_eq!(*offset.get_or_insert(o), o, "one window per sample");
            }
        }
        offsets.insert(offset.unwrap());
    }
    assert!(offsets.len() > 1, "windows move with the seed: {offsets:?}");

    let empty = tempfile::tempdir().unwrap();
    let err = ImageFolder::open(empty.path()).unwrap_err().to_string();
    assert!(err.contains("no background images"), "{err}");
}

#[test]
fn occlusion_removes_the_occluders_pixels_and_pastes_their_colour() {
    let frame = cube_frame("one", &[ONE]);
    // Two cubes of another frame: one over the left part of ONE's mask, one far from it.
    let mut other = cube_frame(
        "occluders",
        &[
            Cube {
                obj_id: 2,
                angle_deg: 0.0,
                t_mm: [-23.5, -10.0, 500.0],
            },
            Cube {
                obj_id: 3,
                angle_deg: 0.0,
                t_mm: [-150.0, 80.0, 600.0],
            },
        ],
    );
    other.rgb = RgbImage::from_pixel(K.width, K.height, Rgb([250, 0, 250]));
    let front: Vec<(u32, u32)> = (0..K.height)
        .flat_map(|v| (0..K.width).map(move |u| (u, v)))
        .filter(|&(u, v)| other.objects[0].mask_visib.get_pixel(u, v)[0] != 0)
        .collect();
    let mask = &frame.objects[0].mask_visib;
    let covered = front
        .iter()
        .filter(|&&(u, v)| mask.get_pixel(u, v)[0] != 0)
        .count();
    assert!(covered > 50 && covered < 400, "{covered} pixels covered");

    let pastes = Pastes {
        backgrounds: None,
        occluders: Some(Arc::new(FrameList {
            name: "occluders".into(),
            frames: vec![other],
        })),
    };
    let occluded = |min_remaining_px| Augmentation {
        occlusion: Some(Occlusion {
            tries: 3,
            instances: 2,
            min_remaining_px,
        }),
        ..Augmentation::off()
    };
    let s = sample_with(&frame, 0, &table(), &options(occluded(100)), &pastes, 8)
        .unwrap()
        .unwrap();
    // The crop is grown from the box of what remains visible.
    let mut remaining = mask.clone();
    for &(u, v) in &front {
        remaining.put_pixel(u, v, image::Luma([0]));
    }
    let tight = PixelBox::of_mask(&remaining).unwrap();
    assert!(tight.cmin > 72, "{tight:?}");
    assert_eq!(s.crop, densefusion_crop(tight, K.width, K.height));
    for i in 0..s.choose.len() {
        let (u, v) = s.pixel(i);
        assert!(!front.contains(&(u, v)), "({u}, {v}) is behind an occluder");
        assert!(mask.get_pixel(u, v)[0] != 0);
    }
    let mut pasted = 0;
    for v in s.crop.rmin..s.crop.rmax {
        for u in s.crop.cmin..s.crop.cmax {
            if front.contains(&(u, v)) {
                pasted += 1;
                assert_colour(&s, u, v, [250, 0, 250]);
            } else {
                assert_colour(&s, u, v, fixtures::colour(u, v));
            }
        }
    }
    assert!(pasted > 0);

    // When too little would remain, every try fails and the sample is made unoccluded.
    let kept = sample_with(&frame, 0, &table(), &options(occluded(640)), &pastes, 8)
        .unwrap()
        .unwrap();
    let plain = sample(&frame, 0, &table(), &options(Augmentation::off()), 8).unwrap();
    assert_eq!(fixtures::bits(&kept), fixtures::bits(&plain));
}

#[test]
fn pixel_noise_has_the_asked_sigma_on_the_0_255_scale() {
    let frame = cube_frame("one", &[ONE]);
    let clean = sample(&frame, 0, &table(), &options(Augmentation::off()), 4).unwrap();
    let augment = Augmentation {
        pixel_noise_sigma: 7.0,
        ..Augmentation::off()
    };
    let noisy = sample(&frame, 0, &table(), &options(augment), 4).unwrap();
    assert_eq!(noisy.choose, clean.choose);
    let plane = clean.crop.area();
    let noise: Vec<f64> = (0..3 * plane)
        .map(|i| f64::from(noisy.image[i] - clean.image[i]) * STD[i / plane])
        .collect();
    let n = noise.len() as f64;
    let mean = noise.iter().sum::<f64>() / n;
    let sd = (noise.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    // 4800 values: the mean's standard error is 0.1, the deviation's 0.07.
    assert!(mean.abs() < 0.5, "mean {mean}");
    assert!((sd - 7.0).abs() < 0.35, "sd {sd}");
    // Not rounded to whole levels: the noise goes onto the float values.
    assert!(noise.iter().any(|x| (x - x.round()).abs() > 0.1));
}

#[test]
fn asking_for_a_paste_without_a_source_is_an_error() {
    let frame = cube_frame("one", &[ONE]);
    let augment = Augmentation {
        background: true,
        ..Augmentation::off()
    };
    let err = sample_with(&frame, 0, &table(), &options(augment), &Pastes::none(), 1)
        .unwrap_err()
        .to_string();
    assert!(err.contains("augment.background"), "{err}");
}
