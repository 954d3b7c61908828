//! Seeded random streams: every random choice of a run is drawn from a stream named by
//! (run seed, scene index, view index, purpose), never from thread scheduling or a clock.
//!
//! The tuple is hashed with splitmix64 (Steele, Lea and Flood 2014; the mixer of Java's
//! `SplittableRandom`), folding in one value at a time: `h = mix(h ^ value)` starting from a
//! fixed constant. The 256-bit ChaCha8 seed is four further splitmix64 outputs of `h`. The
//! mapping is fixed: changing it changes every dataset, so it is part of the output format.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The view index of streams that belong to the whole scene rather than to one view.
pub const SCENE: u64 = u64::MAX;

/// Purposes of the streams. Composition uses the values below 100; 100 and above are for the
/// frame pipeline and shading, which pick their own (documented) values there.
pub mod purpose {
    /// Which models a scene holds.
    pub const OBJECTS: u64 = 1;
    /// Per-object materials.
    pub const MATERIALS: u64 = 2;
    /// Support and wall textures.
    pub const ENVIRONMENT: u64 = 3;
    /// Object poses (physics start poses or stable placement).
    pub const PLACEMENT: u64 = 4;
    /// One view's camera pose.
    pub const CAMERA: u64 = 5;
    /// One view's lights and ambient term.
    pub const LIGHTS: u64 = 6;
    /// One view's ceiling light (`[lighting.ceiling]`).
    pub const CEILING: u64 = 7;
    /// Per-object metallic (`materials.metallic`).
    pub const METALLIC: u64 = 8;
    /// First value free for users outside composition.
    pub const USER: u64 = 100;
}

/// The SplitMix64 finaliser: a bijection of `u64` whose output bits each depend on every
/// input bit. The per-pixel samplers of shading use it directly.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One splitmix64 output: the golden-ratio increment, then [`mix64`].
pub fn splitmix64(x: u64) -> u64 {
    mix64(x.wrapping_add(0x9E37_79B9_7F4A_7C15))
}

/// Hashes a sequence of values into one (order matters).
pub fn hash(values: &[u64]) -> u64 {
    values
        .iter()
        .fold(0x6A09_E667_F3BC_C908, |h, &v| splitmix64(h ^ v))
}

/// The ChaCha8 stream of `(run_seed, scene_index, view_index, purpose)`. Use [`SCENE`] as the
/// view index for scene-wide streams.
pub fn stream(run_seed: u64, scene_index: u64, view_index: u64, purpose: u64) -> ChaCha8Rng {
    let h = hash(&[run_seed, scene_index, view_index, purpose]);
    let mut seed = [0u8; 32];
    for (i, chunk) in seed.chunks_exact_mut(8).enumerate() {
        chunk.copy_from_slice(&splitmix64(h ^ (i as u64 + 1)).to_le_bytes());
    }
    ChaCha8Rng::from_seed(seed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_differ_per_field_and_repeat_per_tuple() {
        let draw = |s: u64, i: u64, v: u64, p: u64| stream(s, i, v, p).random::<u64>();
        let base = draw(1, 2, 3, 4);
        assert_eq!(base, draw(1, 2, 3, 4));
        for other in [
            draw(0, 2, 3, 4),
            draw(1, 0, 3, 4),
            draw(1, 2, 0, 4),
            draw(1, 2, 3, 0),
        ] {
            assert_ne!(base, other);
        }
        // Swapping two fields is a different stream.
        assert_ne!(draw(2, 1, 3, 4), base);
        // A fixed reference value: the mapping is part of the output format.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }
}
