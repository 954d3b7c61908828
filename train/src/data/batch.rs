//! Batches of training samples for one forward pass each.
//!
//! The colour encoder takes a batch of crops of one size, and DenseFusion's crops come in many
//! sizes (multiples of 40 pixels on each side), so samples are grouped by their network crop
//! size: each size has its own bucket, and a bucket that fills up is a batch. Padding the
//! crops to a common size instead would change what the encoder sees (its pyramid pooling
//! averages over the whole crop), so training and inference would disagree.
//!
//! The grouping depends only on the order the samples arrive in, so the batches are as
//! deterministic as the loader's sample order.

use burn::prelude::*;

use super::sample::{PoseSample, PoseTensors};

/// Groups samples by `image_hw` into batches of `batch_size`.
#[derive(Debug)]
pub struct SizeBatcher {
    batch_size: usize,
    /// Open buckets in the order their first sample arrived.
    buckets: Vec<([usize; 2], Vec<PoseSample>)>,
}

impl SizeBatcher {
    /// # Panics
    /// When `batch_size` is 0.
    pub fn new(batch_size: usize) -> Self {
        assert!(
            batch_size >= 1,
            "SizeBatcher: batch_size must be at least 1"
        );
        SizeBatcher {
            batch_size,
            buckets: Vec::new(),
        }
    }

    /// Adds a sample; returns its bucket as a batch when that makes it full.
    pub fn push(&mut self, sample: PoseSample) -> Option<Vec<PoseSample>> {
        let hw = sample.image_hw;
        let at = match self.buckets.iter().position(|(k, _)| *k == hw) {
            Some(i) => i,
            None => {
                self.buckets.push((hw, Vec::with_capacity(self.batch_size)));
                self.buckets.len() - 1
            }
        };
        self.buckets[at].1.push(sample);
        (self.buckets[at].1.len() >= self.batch_size).then(|| self.buckets.remove(at).1)
    }

    /// The samples held back: the partial buckets, oldest first (the end of an epoch).
    pub fn drain(&mut self) -> Vec<Vec<PoseSample>> {
        std::mem::take(&mut self.buckets)
            .into_iter()
            .map(|(_, b)| b)
            .collect()
    }

    /// Samples waiting in partial buckets.
    pub fn pending(&self) -> usize {
        self.buckets.iter().map(|(_, b)| b.len()).sum()
    }
}

/// The tensors of samples with one crop size, N and M, stacked along the batch axis.
///
/// # Panics
/// When `samples` is empty or their crop sizes, N or M differ.
pub fn stack_tensors(samples: &[PoseSample], device: &Device) -> PoseTensors {
    let first = samples.first().expect("stack_tensors: no samples");
    for s in samples {
        assert!(
            s.image_hw == first.image_hw
                && s.num_points() == first.num_points()
                && s.num_model_points() == first.num_model_points(),
            "stack_tensors: {} has crop {:?}, N {} and M {}; {} has {:?}, {} and {}",
            s.source,
            s.image_hw,
            s.num_points(),
            s.num_model_points(),
            first.source,
            first.image_hw,
            first.num_points(),
            first.num_model_points()
        );
    }
    let parts: Vec<PoseTensors> = samples.iter().map(|s| s.tensors(device)).collect();
    if parts.len() == 1 {
        return parts.into_iter().next().expect("one part");
    }
    macro_rules! cat {
        ($field:ident) => {
            Tensor::cat(parts.iter().map(|p| p.$field.clone()).collect(), 0)
        };
    }
    PoseTensors {
        image: cat!(image),
        points: cat!(points),
        choose: cat!(choose),
        model_points: cat!(model_points),
        target: cat!(target),
        class: cat!(class),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::synthetic_sample;
    use pam_infer::model::PoseNetConfig;

    fn sample(hw: [usize; 2], seed: u64) -> PoseSample {
        let net = PoseNetConfig::cpu(20, 1).with_crop_scale(1.0);
        synthetic_sample(&net, hw, 10, seed)
    }

    #[test]
    fn batches_hold_one_crop_size_and_come_out_in_arrival_order() {
        let mut b = SizeBatcher::new(2);
        let (a, c) = ([40, 40], [40, 80]);
        assert!(b.push(sample(a, 0)).is_none());
        assert!(b.push(sample(c, 1)).is_none());
        let full = b.push(sample(a, 2)).expect("the 40x40 bucket is full");
        let seeds: Vec<String> = full.iter().map(|s| s.source.frame.clone()).collect();
        assert_eq!(seeds, ["synthetic (seed 0)", "synthetic (seed 2)"]);
        assert!(b.push(sample(a, 3)).is_none());
        assert_eq!(b.pending(), 2);
        let rest = b.drain();
        assert_eq!(rest.len(), 2);
        assert_eq!(rest[0][0].image_hw, c, "the older bucket first");
        assert_eq!(rest[1][0].image_hw, a);
        assert_eq!(b.pending(), 0);
    }

    #[test]
    fn batch_size_one_passes_every_sample_straight_through() {
        let mut b = SizeBatcher::new(1);
        for seed in 0..3 {
            let got = b.push(sample([40, 40], seed)).expect("a batch of one");
            assert_eq!(got.len(), 1);
        }
        assert!(b.drain().is_empty());
    }

    #[test]
    fn stacked_tensors_keep_each_sample_in_its_row() {
        let dev = Device::default();
        let s = [sample([40, 80], 5), sample([40, 80], 6)];
        let t = stack_tensors(&s, &dev);
        assert_eq!(t.image.dims(), [2, 3, 40, 80]);
        assert_eq!(t.points.dims(), [2, 20, 3]);
        assert_eq!(t.choose.dims(), [2, 20]);
        assert_eq!(t.target.dims(), [2, 10, 3]);
        let row: Vec<f32> = t.points.slice(1..2).into_data().try_to_vec().unwrap();
        let expected: Vec<f32> = s[1].points_m.iter().flatten().copied().collect();
        assert_eq!(row, expected);
    }

    #[test]
    #[should_panic(expected = "stack_tensors")]
    fn mixed_crop_sizes_are_refused() {
        stack_tensors(
            &[sample([40, 40], 0), sample([40, 80], 1)],
            &Device::default(),
        );
    }
}
