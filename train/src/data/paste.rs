//! The pasting augmentations of DenseFusion's YCB-Video loader (`datasets/ycb/dataset.py`): a
//! background behind the objects, and instances of another frame pasted over the object.
//!
//! - Background: the pixels of the crop that belong to no annotated instance are replaced by
//!   a random image (from a folder, or the colour image of a random frame), jittered like the
//!   frame. DenseFusion adds the background to its black-backed synthetic frames; ours are
//!   rendered with a scene behind the objects, so the pixels are replaced instead.
//! - Occlusion: up to `tries` times, a random frame of the occluder source is drawn with
//!   `instances` of its instances; their visible pixels are removed from the instance's mask,
//!   and the try is kept when enough of the mask remains. The occluders' colour (jittered) is
//!   then pasted over the crop. Depth is left as it is, as in DenseFusion: the removed pixels
//!   simply give no points.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use image::imageops::{self, FilterType};
use image::{GrayImage, RgbImage};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use scenes::AnnotatedObject;

use super::jitter::ColorJitter;
use super::options::Occlusion;
use super::source::FrameSource;
use crate::error::{Result, TrainError};

/// Images to paste behind the objects, by index. Object-safe and shared between threads.
pub trait BackgroundSource: Send + Sync {
    /// A short name for messages.
    fn name(&self) -> &str;
    /// Number of images.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Image `i`, read from its file; errors name the file.
    fn image(&self, i: usize) -> Result<RgbImage>;
}

/// The PNG and JPEG files of a folder (not its sub-folders), in name order.
#[derive(Debug, Clone)]
pub struct ImageFolder {
    name: String,
    paths: Vec<PathBuf>,
}

impl ImageFolder {
    /// Lists the folder's `.png`, `.jpg` and `.jpeg` files (any case); a folder without one
    /// is an error.
    pub fn open(dir: &Path) -> Result<ImageFolder> {
        let entries = std::fs::read_dir(dir).map_err(|e| scenes::Error::io(dir, e))?;
        let mut paths = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| scenes::Error::io(dir, e))?.path();
            let image = path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"));
            if image && path.is_file() {
                paths.push(path);
            }
        }
        if paths.is_empty() {
            return Err(scenes::Error::format(
                dir,
                "folder",
                "no background images; expected .png or .jpg files",
            )
            .into());
        }
        paths.sort();
        Ok(ImageFolder {
            name: dir.display().to_string(),
            paths,
        })
    }

    pub fn paths(&self) -> &[PathBuf] {
        &self.paths
    }
}

impl BackgroundSource for ImageFolder {
    fn name(&self) -> &str {
        &self.name
    }

    fn len(&self) -> usize {
        self.paths.len()
    }

    fn image(&self, i: usize) -> Result<RgbImage> {
        let path = self.paths.get(i).ok_or_else(|| {
            TrainError::Invalid(format!(
                "{}: background {i} asked for, but the folder has {}",
                self.name,
                self.paths.len()
            ))
        })?;
        Ok(scenes::bop::images::read_rgb(path, None)?)
    }
}

/// The colour images of a frame source as backgrounds (DenseFusion pastes real frames behind
/// its synthetic ones).
#[derive(Clone)]
pub struct FrameBackgrounds(pub Arc<dyn FrameSource>);

impl BackgroundSource for FrameBackgrounds {
    fn name(&self) -> &str {
        self.0.name()
    }

    fn len(&self) -> usize {
        self.0.len()
    }

    fn image(&self, i: usize) -> Result<RgbImage> {
        Ok(self.0.frame(i)?.rgb)
    }
}

/// The sources the pasting augmentations draw from. Either may be absent when its
/// augmentation is off.
#[derive(Clone, Default)]
pub struct Pastes {
    pub backgrounds: Option<Arc<dyn BackgroundSource>>,
    /// Frames whose instances are pasted over the object (DenseFusion: its synthetic frames).
    pub occluders: Option<Arc<dyn FrameSource>>,
}

impl Pastes {
    /// No sources: the pasting augmentations cannot run.
    pub fn none() -> Pastes {
        Pastes::default()
    }
}

impl std::fmt::Debug for Pastes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pastes")
            .field("backgrounds", &self.backgrounds.as_ref().map(|b| b.name()))
            .field("occluders", &self.occluders.as_ref().map(|o| o.name()))
            .finish()
    }
}

/// `img` made `width` x `height`: a random window of it when it is at least that large,
/// otherwise the whole image resized (triangle filter).
pub fn fit_background(img: RgbImage, width: u32, height: u32, rng: &mut ChaCha8Rng) -> RgbImage {
    let (w, h) = img.dimensions();
    if (w, h) == (width, height) {
        return img;
    }
    if w >= width && h >= height {
        let x = rng.random_range(0..=w - width);
        let y = rng.random_range(0..=h - height);
        imageops::crop_imm(&img, x, y, width, height).to_image()
    } else {
        imageops::resize(&img, width, height, FilterType::Triangle)
    }
}

/// A random background of `source`, jittered when `jitter` is given, fitted to the frame.
pub(crate) fn draw_background(
    source: &dyn BackgroundSource,
    width: u32,
    height: u32,
    jitter: Option<&ColorJitter>,
    rng: &mut ChaCha8Rng,
) -> Result<RgbImage> {
    if source.is_empty() {
        return Err(TrainError::Invalid(format!(
            "background source {} has no images",
            source.name()
        )));
    }
    let mut img = source.image(rng.random_range(0..source.len()))?;
    if let Some(j) = jitter {
        j.apply(&mut img, rng);
    }
    Ok(fit_background(img, width, height, rng))
}

/// Replaces the pixels of `crop` in `rgb` that belong to none of `objects` by `background`'s.
pub(crate) fn paste_background(
    rgb: &mut RgbImage,
    background: &RgbImage,
    objects: &[AnnotatedObject],
    crop: pam_infer::pipeline::PixelBox,
) {
    let w = rgb.width() as usize;
    for v in crop.rmin..crop.rmax {
        for u in crop.cmin..crop.cmax {
            let i = v as usize * w + u as usize;
            if objects.iter().all(|o| o.mask_visib.as_raw()[i] == 0) {
                rgb.put_pixel(u, v, *background.get_pixel(u, v));
            }
        }
    }
}

/// The occluders accepted for one sample: their visible pixels and their (jittered) colour.
pub(crate) struct Front {
    pub mask: GrayImage,
    pub rgb: RgbImage,
}

impl Front {
    /// Pastes the occluders' colour over `rgb` inside `crop`.
    pub(crate) fn paste(&self, rgb: &mut RgbImage, crop: pam_infer::pipeline::PixelBox) {
        for v in crop.rmin..crop.rmax {
            for u in crop.cmin..crop.cmax {
                if self.mask.get_pixel(u, v)[0] != 0 {
                    rgb.put_pixel(u, v, *self.rgb.get_pixel(u, v));
                }
            }
        }
    }
}

/// Tries to occlude `mask` (the instance's visible pixels, 0/255) with instances of random
/// frames of `occluders`. Returns the remaining mask and the occluders, or `None` when no try
/// left at least `occlusion.min_remaining_px` pixels and more than `min_valid_depth_px` of
/// them with depth. Frames of another size than the mask, or with fewer instances than
/// `occlusion.instances`, count as failed tries.
pub(crate) fn occlude(
    mask: &GrayImage,
    depth_mm: &[f32],
    occluders: &dyn FrameSource,
    occlusion: &Occlusion,
    min_valid_depth_px: usize,
    jitter: Option<&ColorJitter>,
    rng: &mut ChaCha8Rng,
) -> Result<Option<(GrayImage, Front)>> {
    if occluders.is_empty() {
        return Err(TrainError::Invalid(format!(
            "occluder source {} has no frames",
            occluders.name()
        )));
    }
    for _ in 0..occlusion.tries {
        let other = occluders.frame(rng.random_range(0..occluders.len()))?;
        if other.rgb.dimensions() != mask.dimensions() || other.objects.len() < occlusion.instances
        {
            continue;
        }
        let picked =
            rand::seq::index::sample(rng, other.objects.len(), occlusion.instances).into_vec();
        let mut front = GrayImage::new(mask.width(), mask.height());
        for &k in &picked {
            let m = other.objects[k].mask_visib.as_raw();
            for (f, &o) in front.iter_mut().zip(m) {
                if o != 0 {
                    *f = 255;
                }
            }
        }
        let mut remaining = mask.clone();
        let (mut visible, mut valid) = (0usize, 0usize);
        for ((r, &f), &d) in remaining.iter_mut().zip(front.as_raw()).zip(depth_mm) {
            if f != 0 {
                *r = 0;
            }
            if *r != 0 {
                visible += 1;
                if d.is_finite() && d > 0.0 {
                    valid += 1;
                }
            }
        }
        if visible >= occlusion.min_remaining_px && valid > min_valid_depth_px {
            let mut rgb = other.rgb;
            if let Some(j) = jitter {
                j.apply(&mut rgb, rng);
            }
            return Ok(Some((remaining, Front { mask: front, rgb })));
        }
    }
    Ok(None)
}
