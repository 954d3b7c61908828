//! How training samples are made: point counts, the crop rule and the augmentations, with
//! DenseFusion's LineMod and YCB-Video settings as presets (`datasets/linemod/dataset.py`,
//! `datasets/ycb/dataset.py`).
//!
//! The options are serde types so that a training config can hold them as a table; every
//! field has a default (DenseFusion's YCB-Video settings), and unknown fields are refused.

use serde::{Deserialize, Serialize};

use super::jitter::ColorJitter;
use crate::error::{Result, TrainError};

/// Which tight box the crop is grown from (DenseFusion's `get_bbox` in `datasets/*/dataset.py`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CropRule {
    /// The box of the instance's visible mask (after occlusion pasting), DenseFusion's
    /// YCB-Video rule.
    Mask,
    /// The dataset's own box of the instance (LineMod's `obj_bb`, BOP's `bbox_visib`),
    /// clamped as DenseFusion's LineMod loader clamps it; the mask's box where the frame has
    /// none.
    DatasetBox,
}

/// YCB-Video's occlusion pasting: instances of another frame pasted over the crop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Occlusion {
    /// Frames tried before giving up (the sample is then made without occlusion).
    pub tries: usize,
    /// Instances of the other frame pasted at once.
    pub instances: usize,
    /// A try is kept only if at least this many pixels of the instance's mask stay visible
    /// (and more than `min_valid_depth_px` of them have depth). DenseFusion's 1000 is for
    /// 640x480 frames.
    pub min_remaining_px: usize,
}

impl Default for Occlusion {
    /// DenseFusion's YCB-Video loader: 5 tries, 2 instances, 1000 remaining pixels.
    fn default() -> Self {
        Occlusion {
            tries: 5,
            instances: 2,
            min_remaining_px: 1000,
        }
    }
}

/// The augmentations; [`Augmentation::off`] for validation samples.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Augmentation {
    /// torchvision's ColorJitter on the frame and on every pasted image; `None`: off.
    pub color_jitter: Option<ColorJitter>,
    /// Half-width of the uniform translation noise per axis, **metres**, added to both the
    /// cloud and the target (DenseFusion's `noise_trans`, 0.03); 0: off.
    pub translation_noise_m: f32,
    /// Standard deviation of the Gaussian noise added to every colour value of the crop, on
    /// the 0-255 scale, before normalisation and without clamping (DenseFusion: 7 on its
    /// synthetic frames); 0: off.
    pub pixel_noise_sigma: f32,
    /// Replace the crop's pixels that belong to no annotated instance by a random background
    /// image (jittered too). Needs a background source; see [`super::Pastes`].
    pub background: bool,
    /// Occlusion pasting; needs an occluder source ([`super::Pastes`]). `None`: off.
    pub occlusion: Option<Occlusion>,
}

impl Augmentation {
    /// No augmentation: validation samples.
    pub const fn off() -> Self {
        Augmentation {
            color_jitter: None,
            translation_noise_m: 0.0,
            pixel_noise_sigma: 0.0,
            background: false,
            occlusion: None,
        }
    }

    /// DenseFusion's LineMod training: ColorJitter and 3 cm translation noise.
    pub fn linemod() -> Self {
        Augmentation {
            color_jitter: Some(ColorJitter::default()),
            translation_noise_m: 0.03,
            ..Augmentation::off()
        }
    }

    /// DenseFusion's YCB-Video training on real frames: LineMod's plus occlusion pasting.
    pub fn ycb() -> Self {
        Augmentation {
            occlusion: Some(Occlusion::default()),
            ..Augmentation::linemod()
        }
    }

    /// DenseFusion's YCB-Video training on synthetic frames: the real frames' augmentation,
    /// a background pasted behind the objects and pixel noise of sigma 7.
    pub fn ycb_synthetic() -> Self {
        Augmentation {
            background: true,
            pixel_noise_sigma: 7.0,
            ..Augmentation::ycb()
        }
    }

    /// Whether anything random besides the point and model-point subsets happens.
    pub fn is_off(&self) -> bool {
        *self == Augmentation::off()
    }
}

impl Default for Augmentation {
    fn default() -> Self {
        Augmentation::ycb()
    }
}

/// Everything [`super::sample()`] needs to know besides the frame and the objects.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SampleOptions {
    /// Points sampled from the instance's depth, N (DenseFusion: 500 LineMod, 1000 YCB).
    pub num_points: usize,
    /// Model points per sample, M (DenseFusion: 500; 2600 for YCB's refiner stage).
    pub num_model_points: usize,
    pub crop: CropRule,
    /// An instance is used only with **more than** this many visible pixels that have a depth
    /// reading (DenseFusion's `minimum_num_pt`, 50, with its strict comparison).
    pub min_valid_depth_px: usize,
    pub augment: Augmentation,
    /// The estimator's `crop_scale`: the colour crop is resized by it (pam-infer's
    /// `network_crop`), so training sees what inference feeds the network. 1.0: none.
    pub crop_scale: f64,
}

impl SampleOptions {
    /// DenseFusion's LineMod training samples: 500 points, the dataset's box, jitter and
    /// translation noise.
    pub fn linemod() -> Self {
        SampleOptions {
            num_points: 500,
            num_model_points: 500,
            crop: CropRule::DatasetBox,
            min_valid_depth_px: 50,
            augment: Augmentation::linemod(),
            crop_scale: 1.0,
        }
    }

    /// DenseFusion's YCB-Video training samples on real frames: 1000 points, the mask's box,
    /// jitter, translation noise and occlusion pasting. For rendered frames use
    /// `augment: Augmentation::ycb_synthetic()`.
    pub fn ycb() -> Self {
        SampleOptions {
            num_points: 1000,
            num_model_points: 500,
            crop: CropRule::Mask,
            min_valid_depth_px: 50,
            augment: Augmentation::ycb(),
            crop_scale: 1.0,
        }
    }

    /// The same samples without augmentation (validation).
    pub fn without_augmentation(self) -> Self {
        SampleOptions {
            augment: Augmentation::off(),
            ..self
        }
    }

    /// Checks the counts and strengths; the error names the field and the accepted values.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(TrainError::Invalid(format!(
                "sample options: {field}: {message}"
            )))
        };
        if self.num_points == 0 {
            return bad("num_points", "expected at least 1, found 0".into());
        }
        if self.num_model_points == 0 {
            return bad("num_model_points", "expected at least 1, found 0".into());
        }
        let a = &self.augment;
        if let Some(j) = &a.color_jitter {
            j.validate().or_else(|m| bad("augment", m))?;
        }
        if !(a.translation_noise_m.is_finite() && a.translation_noise_m >= 0.0) {
            return bad(
                "augment.translation_noise_m",
                format!(
                    "expected a non-negative number of metres, found {}",
                    a.translation_noise_m
                ),
            );
        }
        if !(a.pixel_noise_sigma.is_finite() && a.pixel_noise_sigma >= 0.0) {
            return bad(
                "augment.pixel_noise_sigma",
                format!(
                    "expected a non-negative standard deviation (0-255 scale), found {}",
                    a.pixel_noise_sigma
                ),
            );
        }
        if let Some(o) = &a.occlusion
            && (o.tries == 0 || o.instances == 0)
        {
            return bad(
                "augment.occlusion",
                format!(
                    "expected at least 1 try and 1 instance, found tries {} and instances {}",
                    o.tries, o.instances
                ),
            );
        }
        Ok(())
    }
}

impl Default for SampleOptions {
    fn default() -> Self {
        SampleOptions::ycb()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_partial_tables_take_defaults() {
        for o in [
            SampleOptions::linemod(),
            SampleOptions::ycb(),
            SampleOptions::ycb().without_augmentation(),
        ] {
            o.validate().unwrap();
        }
        assert!(SampleOptions::ycb().without_augmentation().augment.is_off());
        let o: SampleOptions = serde_json::from_str(
            r#"{"num_points": 200, "crop": "dataset_box", "augment": {"background": true}}"#,
        )
        .unwrap();
        assert_eq!(o.num_points, 200);
        assert_eq!(o.crop, CropRule::DatasetBox);
        assert_eq!(o.num_model_points, 500);
        assert!(o.augment.background);
        assert_eq!(o.augment.translation_noise_m, 0.03);
        let err = serde_json::from_str::<SampleOptions>(r#"{"num_point": 3}"#).unwrap_err();
        assert!(err.to_string().contains("num_point"), "{err}");
    }

    #[test]
    fn bad_values_name_their_field() {
        let mut o = SampleOptions::ycb();
        o.augment.color_jitter = Some(ColorJitter {
            hue: 0.7,
            ..ColorJitter::default()
        });
        let err = o.validate().unwrap_err().to_string();
        assert!(err.contains("hue") && err.contains("0.7"), "{err}");
        let o = SampleOptions {
            num_points: 0,
            ..SampleOptions::linemod()
        };
        assert!(o.validate().unwrap_err().to_string().contains("num_points"));
    }
}
