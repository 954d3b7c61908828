//! One point cloud of a classification set: points with optional normals, the unit-sphere
//! normalisation the ModelNet40 loaders apply, and seeded subsampling and padding.
//!
//! Normalisation follows PointNet++'s `pc_normalize` (charlesq34/pointnet2,
//! `modelnet_dataset.py`): subtract the centroid (the mean of the points, not the bounding-box
//! centre), then divide by the largest distance to it. It is computed in f64 so the written
//! f32 cloud has its centroid at 0 and its farthest point at 1 to f32 rounding.

use glam::{DVec3, Vec3};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};

/// Points of one shape, in whatever unit they were made in (unit-sphere coordinates once
/// [`PointCloud::normalize_unit_sphere`] has run).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    pub points: Vec<Vec3>,
    /// Unit normals, one per point, when the source has them.
    pub normals: Option<Vec<Vec3>>,
}

/// The similarity [`PointCloud::normalize_unit_sphere`] applied: `p' = (p - centre) / scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Normalisation {
    /// The centroid that was subtracted, in the cloud's original unit.
    pub centre: DVec3,
    /// The largest distance to the centroid that was divided by (original unit); 1 for a cloud
    /// whose points all coincide (left at the origin instead of divided by 0).
    pub scale: f64,
}

impl Normalisation {
    /// Maps a normalised point back to the original unit and frame.
    pub fn invert(&self, p: Vec3) -> DVec3 {
        p.as_dvec3() * self.scale + self.centre
    }
}

impl PointCloud {
    /// A cloud; `normals`, when given, must have one entry per point.
    pub fn new(points: Vec<Vec3>, normals: Option<Vec<Vec3>>) -> Result<PointCloud> {
        if let Some(n) = &normals
            && n.len() != points.len()
        {
            return Err(Error::Invalid(format!(
                "{} normals for {} points; expected one per point",
                n.len(),
                points.len()
            )));
        }
        Ok(PointCloud { points, normals })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The mean of the points (f64 sum); zero for an empty cloud.
    pub fn centroid(&self) -> DVec3 {
        if self.points.is_empty() {
            return DVec3::ZERO;
        }
        let sum: DVec3 = self.points.iter().map(|p| p.as_dvec3()).sum();
        sum / self.points.len() as f64
    }

    /// Moves the centroid to the origin and scales the farthest point to distance 1 (PointNet++'s
    /// `pc_normalize`); normals are unchanged (a translation and a uniform scale keep them).
    /// Returns what was applied, so callers can map points back.
    pub fn normalize_unit_sphere(&mut self) -> Normalisation {
        let centre = self.centroid();
        let max = self
            .points
            .iter()
            .map(|p| (p.as_dvec3() - centre).length())
            .fold(0.0f64, f64::max);
        let scale = if max > 0.0 && max.is_finite() {
            max
        } else {
            1.0
        };
        self.apply(Normalisation { centre, scale })
    }

    /// Moves the centroid to the origin and divides by a fixed `scale` (in the cloud's unit),
    /// keeping the cloud's size: clouds of small and large objects stay small and large.
    pub fn normalize_fixed_scale(&mut self, scale: f64) -> Normalisation {
        let centre = self.centroid();
        self.apply(Normalisation { centre, scale })
    }

    /// `p' = (p - centre) / scale` for every point; returns `n`.
    fn apply(&mut self, n: Normalisation) -> Normalisation {
        for p in &mut self.points {
            *p = ((p.as_dvec3() - n.centre) / n.scale).as_vec3();
        }
        n
    }

    /// Drops the normals (a cloud read with them, used without).
    pub fn without_normals(mut self) -> PointCloud {
        self.normals = None;
        self
    }

    /// The points at `indices`, in that order (with their normals).
    pub fn select(&self, indices: &[usize]) -> PointCloud {
        PointCloud {
            points: indices.iter().map(|&i| self.points[i]).collect(),
            normals: self
                .normals
                .as_ref()
                .map(|n| indices.iter().map(|&i| n[i]).collect()),
        }
    }

    /// The first `n` points, as PointNet++'s ModelNet loader takes them. An error when the
    /// cloud has fewer.
    pub fn first(&self, n: usize) -> Result<PointCloud> {
        if n > self.len() {
            return Err(Error::Invalid(format!(
                "asked for the first {n} points of a cloud of {}",
                self.len()
            )));
        }
        Ok(self.select(&(0..n).collect::<Vec<_>>()))
    }

    /// `n` distinct points drawn at random from `seed` (ChaCha8), kept in their original order.
    /// An error when the cloud has fewer than `n`.
    pub fn subsample(&self, n: usize, seed: u64) -> Result<PointCloud> {
        if n > self.len() {
            return Err(Error::Invalid(format!(
                "asked for {n} distinct points of a cloud of {}",
                self.len()
            )));
        }
        Ok(self.select(&subsample_indices(self.len(), n, seed)))
    }

    /// The points (and normals) in a random order drawn from `seed`, so that the first N of
    /// them are a uniform subsample: the order readers that take "the first N points" expect
    /// (PointNet++'s `modelnet40_normal_resampled` files are shuffled the same way).
    pub fn shuffled(&self, seed: u64) -> PointCloud {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
        self.select(&order)
    }

    /// Exactly `n` points: a seeded subsample when there are more, all of them repeated
    /// cyclically when there are fewer (DenseFusion pads its point choice with numpy's `wrap`
    /// mode the same way), the cloud itself when there are `n`. An error on an empty cloud.
    pub fn resample(&self, n: usize, seed: u64) -> Result<PointCloud> {
        if self.is_empty() && n > 0 {
            return Err(Error::Invalid(format!(
                "cannot make {n} points from an empty cloud"
            )));
        }
        if n <= self.len() {
            return self.subsample(n, seed);
        }
        let indices: Vec<usize> = (0..n).map(|i| i % self.len()).collect();
        Ok(self.select(&indices))
    }
}

/// `n` distinct indices below `len`, drawn with ChaCha8 from `seed`, increasing. All of them
/// when `n >= len`.
pub fn subsample_indices(len: usize, n: usize, seed: u64) -> Vec<usize> {
    if n >= len {
        return (0..len).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut idx = rand::seq::index::sample(&mut rng, len, n).into_vec();
    idx.sort_unstable();
    idx
}

/// The seed of item `index` of a set drawn with run seed `seed`: a splitmix64 hash of the two
/// (Steele, Lea and Flood 2014), so neighbouring items and seeds get unrelated streams. Fixed:
/// changing it changes every cloud drawn from a mesh.
pub fn item_seed(seed: u64, index: u64) -> u64 {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    mix(mix(seed) ^ index)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(points: &[[f32; 3]]) -> PointCloud {
        PointCloud::new(points.iter().map(|&p| Vec3::from_array(p)).collect(), None).unwrap()
    }

    #[test]
    fn normalisation_uses_the_centroid_and_the_max_norm() {
        // Centroid (1, 1, 0); the bounding-box centre would be (1.5, 1, 0).
        let mut c = cloud(&[[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 1.0, 0.0]]);
        let n = c.normalize_unit_sphere();
        assert_eq!(n.centre, DVec3::new(1.0, 1.0, 0.0));
        // Distances to it: sqrt(2), sqrt(2), 2.
        assert_eq!(n.scale, 2.0);
        let want = [[-0.5, -0.5, 0.0], [-0.5, 0.5, 0.0], [1.0, 0.0, 0.0]];
        for (p, w) in c.points.iter().zip(want) {
            assert_eq!(p.to_array(), w);
        }
        assert!((n.invert(c.points[2]) - DVec3::new(3.0, 1.0, 0.0)).length() < 1e-12);
        let mut one = cloud(&[[5.0, 5.0, 5.0]]);
        assert_eq!(one.normalize_unit_sphere().scale, 1.0);
        assert_eq!(one.points[0], Vec3::ZERO);
    }

    #[test]
    fn fixed_scale_keeps_the_size() {
        let mut c = cloud(&[[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [3.0, 1.0, 0.0]]);
        let n = c.normalize_fixed_scale(4.0);
        assert_eq!(n.centre, DVec3::new(1.0, 1.0, 0.0));
        assert_eq!(n.scale, 4.0);
        let want = [[-0.25, -0.25, 0.0], [-0.25, 0.25, 0.0], [0.5, 0.0, 0.0]];
        for (p, w) in c.points.iter().zip(want) {
            assert_eq!(p.to_array(), w);
        }
        assert!((n.invert(c.points[2]) - DVec3::new(3.0, 1.0, 0.0)).length() < 1e-12);
    }

    #[test]
    fn subsample_is_seeded_distinct_and_ordered() {
        let c = cloud(&(0..100).map(|i| [i as f32, 0.0, 0.0]).collect::<Vec<_>>());
        let a = c.subsample(10, 3).unwrap();
        assert_eq!(a, c.subsample(10, 3).unwrap());
        assert_ne!(a, c.subsample(10, 4).unwrap());
        let xs: Vec<f32> = a.points.iter().map(|p| p.x).collect();
        assert!(xs.windows(2).all(|w| w[0] < w[1]), "{xs:?}");
        assert!(c.subsample(101, 0).is_err());
        assert_eq!(c.first(3).unwrap().points[2].x, 2.0);
        assert!(c.first(101).is_err());
    }

    #[test]
    fn resample_pads_by_cyclic_repetition() {
        let c = PointCloud::new(
            vec![Vec3::X, Vec3::Y, Vec3::Z],
            Some(vec![Vec3::Z, Vec3::X, Vec3::Y]),
        )
        .unwrap();
        let r = c.resample(7, 0).unwrap();
        let want = [
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::X,
            Vec3::Y,
            Vec3::Z,
            Vec3::X,
        ];
        assert_eq!(r.points, want);
        assert_eq!(r.normals.as_ref().unwrap()[4], Vec3::X);
        assert_eq!(c.resample(3, 9).unwrap(), c);
        assert!(PointCloud::default().resample(1, 0).is_err());
        assert!(PointCloud::new(vec![Vec3::X], Some(vec![])).is_err());
    }

    #[test]
    fn item_seeds_differ_and_are_fixed() {
        assert_ne!(item_seed(0, 0), item_seed(0, 1));
        assert_ne!(item_seed(0, 1), item_seed(1, 0));
        assert_eq!(item_seed(7, 3), item_seed(7, 3));
    }
}
