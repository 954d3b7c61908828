//! Seeds for every random choice of the data pipeline, derived from the run's seed.
//!
//! A sample's randomness must depend only on (run seed, epoch, position in the epoch), never
//! on which thread built it or in what order, so every stream gets its own seed, mixed from
//! its coordinates with SplitMix64's finaliser (a bijection on `u64` with full avalanche:
//! neighbouring coordinates give unrelated seeds).

/// SplitMix64's output function (Steele, Lea and Flood 2014).
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The golden-ratio increment of SplitMix64: keeps a zero coordinate from mixing to zero.
const GOLDEN: u64 = 0x9e37_79b9_7f4a_7c15;

/// A seed for the stream at coordinates `parts` under `base`. Different coordinates (or the
/// same ones in another order) give unrelated seeds.
pub fn derive_seed(base: u64, parts: &[u64]) -> u64 {
    parts
        .iter()
        .fold(mix64(base.wrapping_add(GOLDEN)), |h, &p| {
            mix64(h ^ mix64(p.wrapping_add(GOLDEN)).rotate_left(17))
        })
}

/// The streams of one sample: each random decision of [`super::sample`] draws from its own,
/// so switching one augmentation on or off leaves the others' draws unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub(crate) enum Stream {
    Points = 1,
    ModelPoints = 2,
    Jitter = 3,
    Background = 4,
    Occlusion = 5,
    Translation = 6,
    PixelNoise = 7,
}

impl Stream {
    pub(crate) fn seed(self, sample_seed: u64) -> u64 {
        derive_seed(sample_seed, &[self as u64])
    }
}

/// Tags of the loader's streams, kept apart from a sample's [`Stream`]s.
pub(crate) const SHUFFLE_TAG: u64 = 0x5348_5546; // "SHUF"
pub(crate) const SAMPLE_TAG: u64 = 0x5341_4d50; // "SAMP"

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_give_distinct_seeds() {
        let mut seen = std::collections::HashSet::new();
        for base in 0..4u64 {
            for a in 0..16u64 {
                for b in 0..16u64 {
                    assert!(seen.insert(derive_seed(base, &[a, b])));
                }
            }
        }
        assert_ne!(derive_seed(1, &[2, 3]), derive_seed(1, &[3, 2]));
        assert_ne!(derive_seed(0, &[]), derive_seed(0, &[0]));
        assert_eq!(derive_seed(9, &[1, 2]), derive_seed(9, &[1, 2]));
    }
}
