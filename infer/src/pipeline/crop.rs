//! Pixel boxes and DenseFusion's crop rule (the "border list" of `get_bbox` in
//! `datasets/*/dataset.py`).
//!
//! DenseFusion feeds the colour encoder a rectangular crop whose sides are multiples of 40
//! pixels, so that the encoder's stride of 8 gives whole feature maps. The crop is derived
//! from a tight box around the object; the released weights were trained and evaluated on
//! exactly these crops, so the rules here follow the reference `get_bbox` to the pixel,
//! including its integer divisions and its clamping quirks.

use image::GrayImage;

/// A rectangle of pixels: rows `rmin..rmax`, columns `cmin..cmax` (max ends exclusive), as
/// DenseFusion slices `img[:, rmin:rmax, cmin:cmax]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelBox {
    /// First row (inclusive).
    pub rmin: u32,
    /// Last row + 1 (exclusive).
    pub rmax: u32,
    /// First column (inclusive).
    pub cmin: u32,
    /// Last column + 1 (exclusive).
    pub cmax: u32,
}

/// DenseFusion's crops are built from these steps: every side becomes a multiple of it.
pub const CROP_STEP: u32 = 40;

impl PixelBox {
    pub fn new(rmin: u32, rmax: u32, cmin: u32, cmax: u32) -> Self {
        PixelBox {
            rmin,
            rmax,
            cmin,
            cmax,
        }
    }

    /// Number of rows (0 when `rmax <= rmin`).
    pub fn height(&self) -> u32 {
        self.rmax.saturating_sub(self.rmin)
    }

    /// Number of columns (0 when `cmax <= cmin`).
    pub fn width(&self) -> u32 {
        self.cmax.saturating_sub(self.cmin)
    }

    /// Number of pixels.
    pub fn area(&self) -> usize {
        self.height() as usize * self.width() as usize
    }

    pub fn is_empty(&self) -> bool {
        self.area() == 0
    }

    /// Whether pixel (column `u`, row `v`) lies inside.
    pub fn contains(&self, u: u32, v: u32) -> bool {
        (self.rmin..self.rmax).contains(&v) && (self.cmin..self.cmax).contains(&u)
    }

    /// Whether the box lies inside a `width` x `height` image.
    pub fn fits_in(&self, width: u32, height: u32) -> bool {
        self.rmin <= self.rmax
            && self.cmin <= self.cmax
            && self.rmax <= height
            && self.cmax <= width
    }

    /// The tight box of the non-zero pixels of `mask`: first and last rows and columns that
    /// hold one, max ends +1 (DenseFusion's YCB-Video training rule). `None` for an empty mask.
    pub fn of_mask(mask: &GrayImage) -> Option<PixelBox> {
        let (w, h) = mask.dimensions();
        let raw = mask.as_raw();
        let (mut rmin, mut rmax, mut cmin, mut cmax) = (u32::MAX, 0, u32::MAX, 0);
        for v in 0..h {
            let row = &raw[(v * w) as usize..((v + 1) * w) as usize];
            let (Some(first), Some(last)) = (
                row.iter().position(|&p| p != 0),
                row.iter().rposition(|&p| p != 0),
            ) else {
                continue;
            };
            rmin = rmin.min(v);
            rmax = v + 1;
            cmin = cmin.min(first as u32);
            cmax = cmax.max(last as u32 + 1);
        }
        (rmin != u32::MAX).then_some(PixelBox::new(rmin, rmax, cmin, cmax))
    }

    /// From a BOP / LineMod `[x, y, w, h]` box (`obj_bb`, `bbox_visib`, OpenCV's
    /// `boundingRect`), clamped to a `width` x `height` image exactly as DenseFusion's LineMod
    /// `get_bbox` does: a negative start becomes 0, and an end at or past the image edge
    /// becomes `width - 1` / `height - 1`. That rule drops the last row or column of a box
    /// that touches the edge; it is kept because the released LineMod weights saw those crops.
    ///
    /// `None` when nothing of the box is left inside the image (BOP writes `[-1, -1, -1, -1]`
    /// for an invisible object). A box of zero width or height is returned as is: DenseFusion
    /// still crops around it.
    pub fn from_bop_bbox(bbox: [i32; 4], width: u32, height: u32) -> Option<PixelBox> {
        if width == 0 || height == 0 {
            return None;
        }
        let [x, y, w, h] = bbox.map(i64::from);
        let clamp = |start: i64, len: i64, size: u32| -> Option<(u32, u32)> {
            let size = i64::from(size);
            let lo = start.max(0);
            let hi = if start + len >= size {
                size - 1
            } else {
                start + len
            };
            (hi >= lo).then_some((lo as u32, hi as u32))
        };
        let (rmin, rmax) = clamp(y, h, height)?;
        let (cmin, cmax) = clamp(x, w, width)?;
        Some(PixelBox::new(rmin, rmax, cmin, cmax))
    }
}

/// The next value of DenseFusion's border list `[-1, 40, 80, ..., 640, 680]` strictly above
/// `side`, or `side` itself when it already is a border: the smallest positive multiple of 40
/// at or above `side` (0 becomes 40). DenseFusion's list stops at 680; ours extends in steps
/// of 40 as far as needed, which agrees with it on every side up to 680 and so on every box
/// inside a 640x480 image.
pub fn border_above(side: u32) -> u32 {
    side.div_ceil(CROP_STEP).max(1) * CROP_STEP
}

/// One axis of the crop: grow `lo..hi` to the next border, recentre, shift inside `0..size`.
fn crop_axis(lo: u32, hi: u32, size: u32) -> (u32, u32) {
    let side = i64::from(border_above(hi - lo));
    // Both ends are non-negative, so Rust's integer division is Python's int((a + b) / 2).
    let centre = (i64::from(lo) + i64::from(hi)) / 2;
    let size = i64::from(size);
    let (mut a, mut b) = (centre - side / 2, centre + side / 2);
    if a < 0 {
        b -= a;
        a = 0;
    }
    if b > size {
        a -= b - size;
        b = size;
    }
    // Only a side larger than the image gets here with a < 0 (never in a 640x480 image);
    // DenseFusion would slice with a negative start, we keep the whole image instead.
    (a.max(0) as u32, b as u32)
}

/// DenseFusion's crop around the tight box `tight` in a `width` x `height` image (`get_bbox`):
/// each side is replaced by the next border value strictly above it (a side equal to a
/// border is kept), the box is recentred on `int((min + max) / 2)` with `centre -/+ side / 2`,
/// then shifted back inside the image keeping its size.
///
/// For images other than 640x480 the border list extends in steps of 40 (see
/// [`border_above`]). A crop side larger than the image (a tight box taller than the largest
/// multiple of 40 that fits) is clamped to the whole image, so that side is then not a
/// multiple of 40. A `tight` box reaching past the image is first clamped to it.
pub fn densefusion_crop(tight: PixelBox, width: u32, height: u32) -> PixelBox {
    let rmax = tight.rmax.min(height);
    let cmax = tight.cmax.min(width);
    let (rmin, rmax) = crop_axis(tight.rmin.min(rmax), rmax, height);
    let (cmin, cmax) = crop_axis(tight.cmin.min(cmax), cmax, width);
    PixelBox::new(rmin, rmax, cmin, cmax)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// DenseFusion's loop over its literal border list, written out independently.
    fn reference_border(side: i64) -> i64 {
        let list: Vec<i64> = std::iter::once(-1)
            .chain((1..=17).map(|k| 40 * k))
            .collect();
        for pair in list.windows(2) {
            if side > pair[0] && side < pair[1] {
                return pair[1];
            }
        }
        side
    }

    #[test]
    fn border_rule_matches_the_literal_list() {
        for side in 0..=680u32 {
            assert_eq!(
                i64::from(border_above(side)),
                reference_border(side.into()),
                "side {side}"
            );
        }
        assert_eq!(border_above(0), 40);
        assert_eq!(border_above(1), 40);
        assert_eq!(border_above(40), 40);
        assert_eq!(border_above(41), 80);
        assert_eq!(border_above(719), 720);
    }

    #[test]
    fn linemod_ape_box_by_hand() {
        // obj_bb [244, 150, 44, 58] of LineMod ape frame 0: rows 150..208, columns 244..288;
        // 58 -> 80, 44 -> 80; centre (179, 266); rows 139..219, columns 226..306.
        let tight = PixelBox::from_bop_bbox([244, 150, 44, 58], 640, 480).unwrap();
        assert_eq!(tight, PixelBox::new(150, 208, 244, 288));
        assert_eq!(
            densefusion_crop(tight, 640, 480),
            PixelBox::new(139, 219, 226, 306)
        );
    }

    #[test]
    fn side_exactly_40_is_kept() {
        let tight = PixelBox::new(100, 140, 200, 240);
        assert_eq!(densefusion_crop(tight, 640, 480), tight);
        // One more row moves the height to the next border (80), centred on (100 + 141) / 2 = 120.
        assert_eq!(
            densefusion_crop(PixelBox::new(100, 141, 200, 240), 640, 480),
            PixelBox::new(80, 160, 200, 240)
        );
    }

    #[test]
    fn one_pixel_box_near_a_corner() {
        let mut mask = GrayImage::new(640, 480);
        mask.put_pixel(630, 10, image::Luma([255]));
        let tight = PixelBox::of_mask(&mask).unwrap();
        assert_eq!(tight, PixelBox::new(10, 11, 630, 631));
        // 1 -> 40; centre (10, 630); rows -10..30 shift down to 0..40; columns 610..650 shift
        // left to 600..640.
        assert_eq!(
            densefusion_crop(tight, 640, 480),
            PixelBox::new(0, 40, 600, 640)
        );
    }

    #[test]
    fn bop_box_at_the_bottom_right_edge() {
        // Ends 480 and 640 become 479 and 639 (DenseFusion's clamp); 29 -> 40, 39 -> 40;
        // centre (929 / 2, 1239 / 2) = (464, 619); rows 444..484 shift up to 440..480.
        let tight = PixelBox::from_bop_bbox([600, 450, 40, 30], 640, 480).unwrap();
        assert_eq!(tight, PixelBox::new(450, 479, 600, 639));
        assert_eq!(
            densefusion_crop(tight, 640, 480),
            PixelBox::new(440, 480, 599, 639)
        );
    }

    #[test]
    fn whole_image_box() {
        // 479 -> 480 and 639 -> 640; centres 239 and 319; start -1 shifts to 0.
        let tight = PixelBox::from_bop_bbox([0, 0, 640, 480], 640, 480).unwrap();
        assert_eq!(
            densefusion_crop(tight, 640, 480),
            PixelBox::new(0, 480, 0, 640)
        );
    }

    #[test]
    fn bop_boxes_outside_the_image_are_none() {
        assert_eq!(PixelBox::from_bop_bbox([-1, -1, -1, -1], 640, 480), None);
        assert_eq!(PixelBox::from_bop_bbox([10, 480, 5, 5], 640, 480), None);
        assert_eq!(PixelBox::from_bop_bbox([-20, 10, 5, 5], 640, 480), None);
        // Partly outside on the left and top: clamped to 0.
        assert_eq!(
            PixelBox::from_bop_bbox([-20, -5, 30, 25], 640, 480),
            Some(PixelBox::new(0, 20, 0, 10))
        );
    }

    #[test]
    fn small_image_with_a_crop_larger_than_it() {
        // 100x60 image: the height 50 -> 80 exceeds 60 and is clamped to 0..60; the width
        // 10 -> 40, centre 15, -5..35 shifts to 0..40.
        let crop = densefusion_crop(PixelBox::new(5, 55, 10, 20), 100, 60);
        assert_eq!(crop, PixelBox::new(0, 60, 0, 40));
        assert!(crop.fits_in(100, 60));
    }

    #[test]
    fn mask_box_spans_all_nonzero_pixels() {
        let mut mask = GrayImage::new(20, 10);
        assert_eq!(PixelBox::of_mask(&mask), None);
        mask.put_pixel(3, 7, image::Luma([1]));
        mask.put_pixel(15, 2, image::Luma([200]));
        mask.put_pixel(9, 4, image::Luma([255]));
        assert_eq!(PixelBox::of_mask(&mask), Some(PixelBox::new(2, 8, 3, 16)));
    }

    /// DenseFusion's LineMod `get_bbox`, transcribed statement by statement.
    fn reference_get_bbox(b: [i64; 4]) -> [i64; 4] {
        let mut bbx = [b[1], b[1] + b[3], b[0], b[0] + b[2]];
        if bbx[0] < 0 {
            bbx[0] = 0;
        }
        if bbx[1] >= 480 {
            bbx[1] = 479;
        }
        if bbx[2] < 0 {
            bbx[2] = 0;
        }
        if bbx[3] >= 640 {
            bbx[3] = 639;
        }
        let [mut rmin, mut rmax, mut cmin, mut cmax] = bbx;
        let r_b = reference_border(rmax - rmin);
        let c_b = reference_border(cmax - cmin);
        let center = [(rmin + rmax) / 2, (cmin + cmax) / 2];
        rmin = center[0] - r_b / 2;
        rmax = center[0] + r_b / 2;
        cmin = center[1] - c_b / 2;
        cmax = center[1] + c_b / 2;
        if rmin < 0 {
            rmax += -rmin;
            rmin = 0;
        }
        if cmin < 0 {
            cmax += -cmin;
            cmin = 0;
        }
        if rmax > 480 {
            rmin -= rmax - 480;
            rmax = 480;
        }
        if cmax > 640 {
            cmin -= cmax - 640;
            cmax = 640;
        }
        [rmin, rmax, cmin, cmax]
    }

    #[test]
    fn agrees_with_the_reference_on_many_boxes() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(40);
        for _ in 0..20_000 {
            let x = rng.random_range(-30..640);
            let y = rng.random_range(-30..480);
            let w = rng.random_range(1..700);
            let h = rng.random_range(1..520);
            let Some(tight) = PixelBox::from_bop_bbox([x, y, w, h], 640, 480) else {
                continue;
            };
            let c = densefusion_crop(tight, 640, 480);
            let expected = reference_get_bbox([x, y, w, h].map(i64::from));
            assert_eq!(
                [c.rmin, c.rmax, c.cmin, c.cmax].map(i64::from),
                expected,
                "bbox {:?}",
                [x, y, w, h]
            );
            assert!(c.fits_in(640, 480));
            assert_eq!(c.height() % 40, 0);
            assert_eq!(c.width() % 40, 0);
        }
    }
}
