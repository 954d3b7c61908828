//! Sensor realism: what a real RGB-D camera would have recorded instead of the ideal render.
//!
//! [`depth::noisy_depth`] turns the G-buffer's exact z-depth into a sensor depth image
//! (axial noise growing with z, lateral jitter, missing depth at grazing angles, at depth
//! edges, out of range and at random, quantisation); [`rgb::noisy_rgb`] adds exposure and
//! white-balance jitter, blur, and shot plus read noise to the linear image before tone
//! mapping. Both are controlled by [`scenes::preset::Sensor`]; with the clean default they
//! return their input unchanged.
//!
//! Ground truth is never touched: these functions read the G-buffer and write new images, so
//! masks, poses and `scene_gt_info` (apart from `px_count_valid`, which counts the nonzero
//! pixels of the noisy depth) come from the ideal render. Every random choice derives from
//! the `seed` argument through per-pixel hashes, so results are identical for any thread
//! count.

pub mod depth;
pub mod rgb;

pub use depth::noisy_depth;
pub use rgb::noisy_rgb;

use scenes::{Error, Result};

/// Checks that a sensor parameter is a finite number of at least `min`.
pub(crate) fn check(name: &str, value: f64, min: f64) -> Result<()> {
    if value.is_finite() && value >= min {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "sensor parameter {name} must be a finite number >= {min}, got {value}"
        )))
    }
}
