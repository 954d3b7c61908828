//! `scene_gt_info.json`: per-instance pixel counts, visible fraction and 2D boxes, with the
//! helpers that compute them as bop_toolkit's `scripts/calc_gt_info.py` does.
//!
//! BOP's rules, which the helpers follow exactly:
//! - boxes are `[x, y, w, h]` with `w = max_x - min_x` (so a one-pixel object has `w = 0`),
//!   `[-1, -1, -1, -1]` when there is no pixel;
//! - `bbox_obj` and `px_count_all` use the whole silhouette, including parts outside the image
//!   (BOP renders on a 3x canvas), and `bbox_obj` is not clipped;
//! - both boxes are `[-1; 4]` when nothing is visible (`px_count_visib == 0`);
//! - `px_count_valid` counts in-image silhouette pixels whose scene depth is nonzero;
//! - `visib_fract = px_count_visib / px_count_all`, 0 when `px_count_all == 0`.

use std::collections::BTreeMap;
use std::path::Path;

use image::GrayImage;
use serde::Serialize;

use super::images::DepthMm;
use super::json::{self, Place};
use crate::error::{Error, Result};

/// One instance's entry in `scene_gt_info.json`, aligned with `scene_gt.json`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GtInfo {
    /// Box of the whole silhouette, `[x, y, w, h]` in pixels, unclipped.
    pub bbox_obj: [i32; 4],
    /// Box of the visible part, `[x, y, w, h]` in pixels.
    pub bbox_visib: [i32; 4],
    /// Silhouette pixels, including those outside the image.
    pub px_count_all: u64,
    /// In-image silhouette pixels with a depth measurement.
    pub px_count_valid: u64,
    /// Visible pixels (the `mask_visib` count).
    pub px_count_visib: u64,
    /// `px_count_visib / px_count_all` (0 when `px_count_all` is 0).
    pub visib_fract: f64,
}

/// The box `[x, y, w, h]` of pixel coordinates as BOP defines it (`w = max - min`), or
/// `[-1, -1, -1, -1]` for no pixels.
pub fn bbox_xywh(pixels: impl IntoIterator<Item = (i32, i32)>) -> [i32; 4] {
    let mut it = pixels.into_iter();
    let Some((x0, y0)) = it.next() else {
        return [-1; 4];
    };
    let (mut min_x, mut min_y, mut max_x, mut max_y) = (x0, y0, x0, y0);
    for (x, y) in it {
        min_x = min_x.min(x);
        min_y = min_y.min(y);
        max_x = max_x.max(x);
        max_y = max_y.max(y);
    }
    [min_x, min_y, max_x - min_x, max_y - min_y]
}

/// `visib / all` as BOP computes it, 0 when `all` is 0.
pub fn visib_fract(px_count_visib: u64, px_count_all: u64) -> f64 {
    if px_count_all > 0 {
        px_count_visib as f64 / px_count_all as f64
    } else {
        0.0
    }
}

/// The nonzero pixels of a mask as `(x, y)`.
fn nonzero(mask: &GrayImage) -> impl Iterator<Item = (u32, u32)> + '_ {
    // A flat scan of the buffer: much faster than per-pixel access in unoptimised builds.
    let w = mask.width().max(1) as usize;
    mask.as_raw()
        .iter()
        .enumerate()
        .filter(|(_, v)| **v != 0)
        .map(move |(i, _)| ((i % w) as u32, (i / w) as u32))
}

impl GtInfo {
    /// Computes the entry from rendered masks.
    ///
    /// - `silhouette`: the object's full silhouette (nonzero = object) on a canvas at least as
    ///   large as the image; image pixel `(0, 0)` is canvas pixel `origin`. BOP uses a 3x
    ///   canvas with `origin = (width, height)`; pass the image-sized `mask` with `(0, 0)` when
    ///   truncated parts are not rendered (then they are not counted).
    /// - `mask_visib`: the visible part, image-sized.
    /// - `depth_mm`: the scene depth (sensor or rendered), image-sized; 0 = missing.
    pub fn compute(
        silhouette: &GrayImage,
        origin: (u32, u32),
        mask_visib: &GrayImage,
        depth_mm: &DepthMm,
    ) -> Result<GtInfo> {
        let (w, h) = mask_visib.dimensions();
        if depth_mm.dimensions() != (w, h) {
            return Err(Error::Invalid(format!(
                "gt_info: depth is {}x{} but mask_visib is {w}x{h}",
                depth_mm.width(),
                depth_mm.height()
            )));
        }
        let fits = |o: u32, n: u32, canvas: u32| o.checked_add(n).is_some_and(|e| e <= canvas);
        if !fits(origin.0, w, silhouette.width()) || !fits(origin.1, h, silhouette.height()) {
            return Err(Error::Invalid(format!(
                "gt_info: a {}x{} silhouette canvas with the image at {origin:?} does not contain the {w}x{h} image",
                silhouette.width(),
                silhouette.height()
            )));
        }
        let (ox, oy) = (i64::from(origin.0), i64::from(origin.1));
        let to_image = |(x, y): (u32, u32)| {
            // Canvas sizes fit in u32, so the shifted coordinates fit in i32 for any real image.
            let xi = (i64::from(x) - ox).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
            let yi = (i64::from(y) - oy).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
            (xi, yi)
        };
        let in_image = |(x, y): (i32, i32)| x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h;

        let silhouette_px: Vec<(i32, i32)> = nonzero(silhouette).map(to_image).collect();
        let px_count_valid = silhouette_px
            .iter()
            .filter(|&&p| in_image(p) && depth_mm.get_pixel(p.0 as u32, p.1 as u32)[0] > 0.0)
            .count() as u64;
        let visible_px: Vec<(i32, i32)> = nonzero(mask_visib)
            .map(|(x, y)| (x as i32, y as i32))
            .collect();
        Ok(GtInfo::from_pixels(
            &silhouette_px,
            &visible_px,
            px_count_valid,
        ))
    }

    /// The entry from the pixels themselves, in image coordinates: the whole silhouette (parts
    /// outside the image included), the visible pixels, and how many silhouette pixels have
    /// non-zero depth. Both boxes are `[-1, -1, -1, -1]` when nothing is visible, as in BOP.
    pub fn from_pixels(
        silhouette: &[(i32, i32)],
        visible: &[(i32, i32)],
        px_count_valid: u64,
    ) -> GtInfo {
        let px_count_all = silhouette.len() as u64;
        let px_count_visib = visible.len() as u64;
        let (bbox_obj, bbox_visib) = if px_count_visib > 0 {
            (
                bbox_xywh(silhouette.iter().copied()),
                bbox_xywh(visible.iter().copied()),
            )
        } else {
            ([-1; 4], [-1; 4])
        };
        GtInfo {
            bbox_obj,
            bbox_visib,
            px_count_all,
            px_count_valid,
            px_count_visib,
            visib_fract: visib_fract(px_count_visib, px_count_all),
        }
    }
}

/// The `  "ID": [...]` line of `scene_gt_info.json`.
pub(crate) fn gt_info_line(file: &Path, im_id: u32, entries: &[GtInfo]) -> Result<String> {
    for (i, e) in entries.iter().enumerate() {
        let what = format!("{}: image {im_id}, entry {i}", file.display());
        json::check_finite(&what, "visib_fract", &[e.visib_fract])?;
    }
    json::entry_line(file, &im_id.to_string(), &entries)
}

/// The whole `scene_gt_info.json` for these entries, in bop_toolkit's layout.
pub fn scene_gt_info_to_json(entries: &BTreeMap<u32, Vec<GtInfo>>) -> Result<String> {
    let file = Path::new(super::layout::SCENE_GT_INFO_JSON);
    json::scene_file(entries, |id, e| gt_info_line(file, id, e))
}

/// Reads `scene_gt_info.json`: image id -> entries aligned with `scene_gt.json`.
pub fn read_scene_gt_info(path: &Path) -> Result<BTreeMap<u32, Vec<GtInfo>>> {
    let mut out = BTreeMap::new();
    for (id, key, value) in json::read_image_map(path)? {
        let p = Place::image(path, &key);
        let list = p.list(&value)?;
        let mut entries = Vec::with_capacity(list.len());
        for (i, item) in list.iter().enumerate() {
            let p = p.entry(i);
            let obj = p.object(item)?;
            let count = |field: &str| -> Result<u64> {
                let n = p.i64(obj, field)?;
                u64::try_from(n).map_err(|_| {
                    p.error(
                        Some(field),
                        format!("expected a non-negative count, found {n}"),
                    )
                })
            };
            entries.push(GtInfo {
                bbox_obj: p.i32s::<4>(obj, "bbox_obj")?,
                bbox_visib: p.i32s::<4>(obj, "bbox_visib")?,
                px_count_all: count("px_count_all")?,
                px_count_valid: count("px_count_valid")?,
                px_count_visib: count("px_count_visib")?,
                visib_fract: p.f64(obj, "visib_fract")?,
            });
        }
        out.insert(id, entries);
    }
    Ok(out)
}
