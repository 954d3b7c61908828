//! Owen-scrambled Sobol points for the path tracer's per-pixel samples (Burley 2020,
//! "Practical Hash-based Owen Scrambling"): the first four Sobol dimensions, shuffled and
//! scrambled by a hash-based nested uniform scramble, and padded to any number of dimensions
//! by drawing each group of four with its own seed.
//!
//! A pixel's key (a hash of run seed, scene, view and pixel) and a dimension group give a
//! sequence; sample `i` is the same whatever else is drawn, on any thread. Within a group the
//! first `2^m` samples of dimensions 0 and 1 form a (0, m, 2)-net in base 2 (one point in every
//! elementary interval of area `2^-m`), and each dimension alone is stratified in `2^m`
//! intervals: the scramble preserves both, as Owen scrambling does.

use crate::compose::rng::mix64;

/// Bits of a Sobol coordinate.
pub const BITS: usize = 32;

/// The generator matrices (as direction numbers, most significant bit first) of Sobol's first
/// four dimensions: van der Corput, then Joe and Kuo's primitive polynomials `x + 1`,
/// `x^2 + x + 1` and `x^3 + x + 1` with initial numbers `[1]`, `[1, 3]` and `[1, 3, 1]`.
pub fn directions() -> [[u32; BITS]; 4] {
    let mut v = [[0u32; BITS]; 4];
    for (k, d) in v[0].iter_mut().enumerate() {
        *d = 1 << (31 - k);
    }
    let params: [(usize, u32, &[u32]); 3] = [(1, 0, &[1]), (2, 1, &[1, 3]), (3, 1, &[1, 3, 1])];
    for (dim, (s, a, m)) in params.into_iter().enumerate() {
        let d = &mut v[dim + 1];
        for k in 0..BITS {
            d[k] = if k < s {
                m[k] << (31 - k)
            } else {
                let mut x = d[k - s] ^ (d[k - s] >> s);
                for i in 1..s {
                    if (a >> (s - 1 - i)) & 1 == 1 {
                        x ^= d[k - i];
                    }
                }
                x
            };
        }
    }
    v
}

/// The unscrambled Sobol coordinate of `index` in dimension `dim` (0..4), as 32 bits: the
/// XOR of the direction numbers of the index's set bits.
pub fn sobol(index: u32, dim: usize, directions: &[[u32; BITS]; 4]) -> u32 {
    let mut x = 0;
    let mut i = index;
    while i != 0 {
        x ^= directions[dim][i.trailing_zeros() as usize];
        i &= i - 1;
    }
    x
}

/// The first four Sobol dimensions as byte tables in bit-reversed order on both sides:
/// `TABLES[d][k][b]` is the reversed coordinate of the index whose reversed bits are
/// `b << 8k`. The generator and bit reversal being linear over GF(2), the reversed coordinate
/// of the index `reverse(y)` is the XOR of four lookups by the bytes of `y`, so a sample's
/// Owen scrambles, which work on reversed bits, need no reversal between them. 16 KiB, which
/// stays in the L1 cache.
struct Tables([[[u32; 256]; 4]; 4]);

fn tables() -> &'static Tables {
    static TABLES: std::sync::OnceLock<Box<Tables>> = std::sync::OnceLock::new();
    TABLES.get_or_init(|| {
        let v = directions();
        let mut t = Box::new(Tables([[[0; 256]; 4]; 4]));
        for (d, dim) in t.0.iter_mut().enumerate() {
            for (k, bytes) in dim.iter_mut().enumerate() {
                for (b, x) in bytes.iter_mut().enumerate() {
                    *x = sobol(((b as u32) << (8 * k)).reverse_bits(), d, &v).reverse_bits();
                }
            }
        }
        t
    })
}

/// `reverse(sobol(reverse(y)))` by table lookups.
#[inline]
fn sobol_reversed(y: u32, dim: &[[u32; 256]; 4]) -> u32 {
    let [b0, b1, b2, b3] = y.to_le_bytes();
    dim[0][b0 as usize] ^ dim[1][b1 as usize] ^ dim[2][b2 as usize] ^ dim[3][b3 as usize]
}

/// Laine and Karras's hash-based permutation, in which every output bit depends only on the
/// input bits below it (a nested scramble read from the least significant bit).
fn laine_karras(mut x: u32, seed: u32) -> u32 {
    x = x.wrapping_add(seed);
    x ^= x.wrapping_mul(0x6c50_b47c);
    x ^= x.wrapping_mul(0xb82f_1e52);
    x ^= x.wrapping_mul(0xc7af_e638);
    x ^= x.wrapping_mul(0x8d22_f6e6);
    x
}

/// A nested uniform (Owen) scramble of a 32-bit fraction: each bit is flipped depending on the
/// bits above it.
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    laine_karras(x.reverse_bits(), seed).reverse_bits()
}

/// Dimension groups whose seeds a [`PixelSampler`] computes once, when it is made: the camera
/// jitter and two groups a bounce for the first four bounces (paths of depth 5).
const CACHED_GROUPS: usize = 9;

/// The sample sequences of one pixel.
#[derive(Debug, Clone)]
pub struct PixelSampler {
    key: u64,
    /// [`group_seeds`] of the first [`CACHED_GROUPS`] groups: every sample of the pixel
    /// reads them.
    cached: [[u32; 5]; CACHED_GROUPS],
}

/// The seeds of dimension group `group` of the sequences keyed by `key`: the shuffle's from
/// one mix of (key, group), the four scrambles' from the halves of two further mixes of it.
fn group_seeds(key: u64, group: u32) -> [u32; 5] {
    let h = mix64(key ^ (u64::from(group) + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let (a, b) = (
        mix64(h ^ 0xD1B5_4A32_D192_ED03),
        mix64(h ^ 0xAEF1_7502_108E_F2D9),
    );
    [
        h as u32,
        a as u32,
        (a >> 32) as u32,
        b as u32,
        (b >> 32) as u32,
    ]
}

impl PixelSampler {
    /// The sequences keyed by `key` (hash the run seed, scene, view and pixel into it).
    pub fn new(key: u64) -> PixelSampler {
        PixelSampler {
            key,
            cached: std::array::from_fn(|g| group_seeds(key, g as u32)),
        }
    }

    /// Sample `index` of dimension group `group` (four dimensions, each in `[0, 1)`).
    pub fn get4(&self, index: u32, group: u32) -> [f32; 4] {
        let t = tables();
        let seeds = match self.cached.get(group as usize) {
            Some(seeds) => *seeds,
            None => group_seeds(self.key, group),
        };
        // `owen_scramble(sobol(owen_scramble(index, s0)), s)`, which is
        // `reverse(lk(reverse(sobol(reverse(lk(reverse(index), s0)))), s))`, with the inner
        // reversals folded into the tables.
        let shuffled_reversed = laine_karras(index.reverse_bits(), seeds[0]);
        std::array::from_fn(|d| {
            let x = laine_karras(sobol_reversed(shuffled_reversed, &t.0[d]), seeds[d + 1])
                .reverse_bits();
            // The top 24 bits, so the f32 is exact and below 1.
            (x >> 8) as f32 * (1.0 / 16_777_216.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tables_give_the_sobol_points() {
        let v = directions();
        let t = tables();
        for i in (0..4096u32).chain([u32::MAX, 0x8000_0001, 0x1234_5678, 0xdead_beef]) {
            for d in 0..4 {
                assert_eq!(
                    sobol_reversed(i.reverse_bits(), &t.0[d]).reverse_bits(),
                    sobol(i, d, &v),
                    "index {i}, dim {d}"
                );
            }
        }
    }

    #[test]
    fn a_sample_is_the_scrambled_point_of_the_shuffled_index() {
        let v = directions();
        for key in [0u64, 7, 0xdead_beef_cafe] {
            let sampler = PixelSampler::new(key);
            for group in [0u32, 3, 8, 9, 40] {
                let seeds = group_seeds(key, group);
                for index in (0..300u32).chain([1 << 20, u32::MAX]) {
                    let shuffled = owen_scramble(index, seeds[0]);
                    let expected: [f32; 4] = std::array::from_fn(|d| {
                        let x = owen_scramble(sobol(shuffled, d, &v), seeds[d + 1]);
                        (x >> 8) as f32 * (1.0 / 16_777_216.0)
                    });
                    assert_eq!(sampler.get4(index, group), expected, "index {index}");
                }
            }
        }
    }
}
