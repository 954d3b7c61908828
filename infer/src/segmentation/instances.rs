//! Instance regions of a label map: the segmentation gives one region per object class, and a
//! frame may hold several instances of one object, so each class region is split into the
//! pieces that are plausibly one object each.
//!
//! The rule, as [`split_instances`] applies it:
//! - two pixels are in one instance when a chain of **4-connected** neighbours (sharing an
//!   edge, not only a corner) of the same class joins them. 4-connectivity keeps two objects
//!   that touch only at a corner apart;
//! - with depth, neighbours whose depths differ by more than
//!   [`InstanceOptions::max_depth_step_mm`] are not connected: a depth jump between
//!   neighbouring pixels is an occlusion boundary, where one instance stands in front of
//!   another. The test applies only when both pixels have a valid depth (finite, > 0); a pixel
//!   without a measurement gives no evidence of a boundary and joins its neighbours;
//! - regions with fewer than [`InstanceOptions::min_pixels`] pixels are dropped: they are the
//!   specks a segmentation network leaves at object borders and in clutter, too small to
//!   carry a pose.
//!
//! Regions come largest first (most pixels); ties go to the smaller class, then to the region
//! whose first pixel in row-major order comes first, so the order is deterministic.

use image::GrayImage;

use super::LabelMap;
use crate::error::{InferError, Result};

/// The thresholds of [`split_instances`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InstanceOptions {
    /// Regions with fewer pixels are dropped.
    pub min_pixels: usize,
    /// Neighbours whose valid depths differ by more than this many millimetres are not
    /// connected.
    pub max_depth_step_mm: f32,
}

impl Default for InstanceOptions {
    /// 50 pixels (well below the few hundred pixels the smallest LineMod object covers at
    /// 640x480, well above a border speck) and 20 mm (a surface inclined at 80 degrees to the
    /// view at 1 m steps about 10 mm per pixel; a gap between two objects is larger).
    fn default() -> Self {
        InstanceOptions {
            min_pixels: 50,
            max_depth_step_mm: 20.0,
        }
    }
}

/// One instance region: a class and its pixels.
#[derive(Debug, Clone, PartialEq)]
pub struct InstanceRegion {
    /// The label of the region (the network's class index plus one; never 0, background).
    pub class: u8,
    /// 255 on the region's pixels, 0 elsewhere; the label map's size.
    pub mask: GrayImage,
    /// Pixels in the region.
    pub pixels: usize,
}

fn valid_depth(d: f32) -> bool {
    d.is_finite() && d > 0.0
}

/// The instance regions of every non-background class of `labels` (see the module doc for the
/// rule and the order). `depth_mm`, when given, holds one depth per pixel in millimetres,
/// row-major like the label map (0 or NaN: no measurement).
pub fn split_instances(
    labels: &LabelMap,
    depth_mm: Option<&[f32]>,
    options: &InstanceOptions,
) -> Result<Vec<InstanceRegion>> {
    let (w, h) = (labels.width as usize, labels.height as usize);
    if let Some(depth) = depth_mm
        && depth.len() != w * h
    {
        return Err(InferError::Invalid(format!(
            "a {w}x{h} label map needs {} depth values, got {}",
            w * h,
            depth.len()
        )));
    }
    let connected = |a: usize, b: usize| -> bool {
        if labels.labels[a] != labels.labels[b] {
            return false;
        }
        match depth_mm {
            Some(d) if valid_depth(d[a]) && valid_depth(d[b]) => {
                (d[a] - d[b]).abs() <= options.max_depth_step_mm
            }
            _ => true,
        }
    };
    // Flood fill from every unvisited object pixel, in row-major order.
    let mut component = vec![u32::MAX; w * h];
    let mut found: Vec<(u8, usize, Vec<usize>)> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if labels.labels[start] == 0 || component[start] != u32::MAX {
            continue;
        }
        let id = found.len() as u32;
        component[start] = id;
        stack.push(start);
        let mut pixels = Vec::new();
        while let Some(p) = stack.pop() {
            pixels.push(p);
            let (u, v) = (p % w, p / w);
            let mut visit = |q: usize| {
                if component[q] == u32::MAX && connected(p, q) {
                    component[q] = id;
                    stack.push(q);
                }
            };
            if u > 0 {
                visit(p - 1);
            }
            if u + 1 < w {
                visit(p + 1);
            }
            if v > 0 {
                visit(p - w);
            }
            if v + 1 < h {
                visit(p + w);
            }
        }
        found.push((labels.labels[start], start, pixels));
    }
    found.retain(|(_, _, pixels)| pixels.len() >= options.min_pixels.max(1));
    found.sort_by(|a, b| {
        b.2.len()
            .cmp(&a.2.len())
            .then(a.0.cmp(&b.0))
            .then(a.1.cmp(&b.1))
    });
    Ok(found
        .into_iter()
        .map(|(class, _, pixels)| {
            let mut raw = vec![0u8; w * h];
            for &p in &pixels {
                raw[p] = 255;
            }
            InstanceRegion {
                class,
                mask: GrayImage::from_raw(labels.width, labels.height, raw)
                    .expect("width * height pixels"),
                pixels: pixels.len(),
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w x h` map with `class` on the pixels `inside` accepts.
    fn map(w: u32, h: u32, f: impl Fn(u32, u32) -> u8) -> LabelMap {
        let labels = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(|(u, v)| f(u, v));
        LabelMap::new(w, h, labels.collect()).unwrap()
    }

    fn options(min_pixels: usize) -> InstanceOptions {
        InstanceOptions {
            min_pixels,
            max_depth_step_mm: 20.0,
        }
    }

    #[test]
    fn two_separated_blobs_of_one_class_are_two_instances_largest_first() {
        // Class 1: a 4x4 block at the left, a 3x3 block at the right, background between.
        let labels = map(12, 6, |u, v| {
            u8::from((u < 4 && v < 4) || ((8..11).contains(&u) && (2..5).contains(&v)))
        });
        let regions = split_instances(&labels, None, &options(1)).unwrap();
        assert_eq!(regions.len(), 2);
        assert_eq!((regions[0].class, regions[0].pixels), (1, 16));
        assert_eq!((regions[1].class, regions[1].pixels), (1, 9));
        assert_eq!(regions[0].mask.get_pixel(0, 0).0, [255]);
        assert_eq!(regions[0].mask.get_pixel(9, 3).0, [0]);
        assert_eq!(regions[1].mask.get_pixel(9, 3).0, [255]);
    }

    #[test]
    fn blobs_touching_at_a_corner_are_apart_and_classes_never_merge() {
        // (0,0)-(1,1) and (2,2)-(3,3) share only a corner; class 2 touches class 1's edge.
        let labels = map(6, 4, |u, v| match (u, v) {
            (0..=1, 0..=1) | (2..=3, 2..=3) => 1,
            (4..=5, _) => 2,
            _ => 0,
        });
        let regions = split_instances(&labels, None, &options(1)).unwrap();
        let summary: Vec<(u8, usize)> = regions.iter().map(|r| (r.class, r.pixels)).collect();
        assert_eq!(summary, vec![(2, 8), (1, 4), (1, 4)]);
    }

    #[test]
    fn a_depth_jump_splits_one_blob_and_missing_depth_does_not() {
        // One 8x4 blob of class 1: the left half at 800 mm, the right half at 850 mm.
        let labels = map(8, 4, |_, _| 1);
        let mut depth: Vec<f32> = (0..32)
            .map(|i| if i % 8 < 4 { 800.0 } else { 850.0 })
            .collect();
        let regions = split_instances(&labels, Some(&depth), &options(1)).unwrap();
        assert_eq!(regions.len(), 2);
        assert_eq!((regions[0].pixels, regions[1].pixels), (16, 16));
        assert_eq!(regions[0].mask.get_pixel(0, 0).0, [255]);
        assert_eq!(regions[0].mask.get_pixel(7, 0).0, [0]);
        // A gentle slope (5 mm per pixel) stays one instance.
        let slope: Vec<f32> = (0..32).map(|i| 800.0 + 5.0 * (i % 8) as f32).collect();
        assert_eq!(
            split_instances(&labels, Some(&slope), &options(1))
                .unwrap()
                .len(),
            1
        );
        // A column without measurements between the halves bridges them: no evidence of an edge.
        for v in 0..4 {
            depth[v * 8 + 4] = 0.0;
        }
        assert_eq!(
            split_instances(&labels, Some(&depth), &options(1))
                .unwrap()
                .len(),
            1
        );
        // Without depth the blob is one instance.
        assert_eq!(
            split_instances(&labels, None, &options(1)).unwrap().len(),
            1
        );
    }

    #[test]
    fn a_tiny_speck_is_dropped() {
        // A 5x5 blob and a 2-pixel speck of the same class.
        let labels = map(10, 6, |u, v| {
            u8::from((u < 5 && v < 5) || (v == 5 && u >= 8))
        });
        let regions = split_instances(&labels, None, &options(10)).unwrap();
        assert_eq!(regions.len(), 1);
        assert_eq!(regions[0].pixels, 25);
        assert_eq!(
            split_instances(&labels, None, &options(2)).unwrap().len(),
            2
        );
        assert!(
            split_instances(&map(4, 4, |_, _| 0), None, &options(1))
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn depth_of_the_wrong_size_is_an_error() {
        let err = split_instances(&map(4, 4, |_, _| 1), Some(&[800.0; 15]), &options(1))
            .unwrap_err()
            .to_string();
        assert!(err.contains("16 depth values, got 15"), "{err}");
    }
}
