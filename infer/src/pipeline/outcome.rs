//! Why an object got no pose: the per-object outcome the pipeline reports instead of failing
//! the whole frame.
//!
//! DenseFusion's LineMod loader returns dummy tensors for an object without usable pixels and
//! its evaluation skips the frame; its YCB evaluation writes a zero pose. We report the object
//! as "not estimated" with one of these reasons, which a user can read and act on.

/// The reason an object's pose was not estimated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NotEstimated {
    /// The object hint selects no pixel inside the crop: an empty mask, or a mask or box that
    /// does not overlap the crop.
    #[error("the object's mask or box selects no pixel inside its crop")]
    EmptyMask,
    /// The object has pixels, but none of them has a depth measurement.
    #[error("none of the object's {object_pixels} pixels has a valid depth measurement")]
    NoValidDepth { object_pixels: usize },
    /// A value that must be a finite number is not (named in the text).
    #[error("non-finite input: {0}")]
    NonFiniteInput(String),
    /// The arguments for this object are unusable (sizes that disagree, a crop outside the
    /// frame, ...): the text names what was given and what was expected.
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// No mask or box was given and the weights have no segmentation network, or the
    /// segmentation found no pixel of this object.
    #[error("no mask or box for this object: {0}")]
    NotDetected(String),
    /// The network produced a non-finite pose (a NaN or infinite output).
    #[error("the network's pose is not finite: {0}")]
    NonFiniteOutput(String),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reasons_read_as_sentences() {
        assert_eq!(
            NotEstimated::NoValidDepth { object_pixels: 12 }.to_string(),
            "none of the object's 12 pixels has a valid depth measurement"
        );
        assert!(
            NotEstimated::NonFiniteInput("point 3 is NaN".into())
                .to_string()
                .contains("point 3 is NaN")
        );
    }
}
