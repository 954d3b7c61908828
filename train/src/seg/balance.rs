//! Median frequency balancing (Eigen and Fergus 2015; the weighting SegNet's authors train
//! with on CamVid): class `c`'s cross-entropy terms are weighted by `median(f) / f_c`, where
//! `f_c` is the class's pixels over the pixels of the images it appears in. The counts come
//! from the training frames' `scene_gt_info.json` (`px_count_visib`), so no mask is decoded;
//! the background is every pixel no trained object covers.

/// The weight of each label (0 the background, `k + 1` class `k`) from its visible pixels and
/// the images holding any of it, for images of `image_pixels` pixels. A label that never
/// appears gets weight 1 (it is never a target, so its weight does not matter).
pub fn median_frequency_weights(pixels: &[u64], images: &[u64], image_pixels: u64) -> Vec<f32> {
    let freq: Vec<Option<f64>> = pixels
        .iter()
        .zip(images)
        .map(|(&p, &n)| (p > 0 && n > 0).then(|| p as f64 / (n as f64 * image_pixels as f64)))
        .collect();
    let mut seen: Vec<f64> = freq.iter().flatten().copied().collect();
    if seen.is_empty() {
        return vec![1.0; pixels.len()];
    }
    seen.sort_by(f64::total_cmp);
    let mid = seen.len() / 2;
    let median = if seen.len().is_multiple_of(2) {
        (seen[mid - 1] + seen[mid]) / 2.0
    } else {
        seen[mid]
    };
    freq.iter()
        .map(|f| f.map_or(1.0, |f| (median / f) as f32))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rare_classes_weigh_more_and_the_median_class_weighs_one() {
        // 10 images of 100 pixels: background 900 pixels, class 1 in 5 images (50 px: f =
        // 0.1), class 2 in 10 images (50 px: f = 0.05), class 3 never.
        let w = median_frequency_weights(&[900, 50, 50, 0], &[10, 5, 10, 0], 100);
        // f = [0.9, 0.1, 0.05]; median 0.1.
        assert!((w[0] - 0.1 / 0.9).abs() < 1e-6, "{w:?}");
        assert!((w[1] - 1.0).abs() < 1e-6);
        assert!((w[2] - 2.0).abs() < 1e-6);
        assert_eq!(w[3], 1.0);
        // An even count takes the mean of the middle two.
        let w = median_frequency_weights(&[800, 100], &[10, 10], 100);
        assert!(
            (w[0] - 0.45 / 0.8).abs() < 1e-6 && (w[1] - 4.5).abs() < 1e-6,
            "{w:?}"
        );
    }
}
