//! Adam as one pass over each parameter's memory (`FusedAdam`), for every trainer.
//!
//! Why: burn's `Adam` updates a parameter through about ten whole-tensor operations (the two
//! moments, the square, the root, the quotient, the scaled difference), each a full read and
//! write of the parameter's size. On flex that costs 31-34 ms a step for the CPU-sized pose
//! network's 4.1 M parameters on this project's 2-core machine; the quick recipe steps every
//! second sample. Here the host reads the parameter, its gradient and both moments once and
//! writes the three results once.
//!
//! The arithmetic is burn's, operation for operation in f32 (`m1 b1 + g (1 - b1)`,
//! `m2 b2 + g^2 (1 - b2)`, `m1 c / (sqrt(m2) + eps sqrt(1 - b2^t))` with
//! `c = sqrt(1 - b2^t) / (1 - b1^t)`, `p - lr u`), so a run is the same to the bit as with
//! `AdamConfig` (tested), and the state is burn's own `AdamState`: checkpoints written by either
//! load in the other. Weight decay is burn's too (`g + wd p`, before the moments); AMSGrad and
//! gradient clipping are left out, no trainer here uses them.

use burn::optim::{AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer};
use burn::prelude::*;
use burn::tensor::TensorData;
use rayon::prelude::*;

/// Elements per parallel chunk: large enough to amortise a task, small enough to spread a
/// 1 M-element layer over the threads.
const CHUNK: usize = 1 << 15;

/// Adam (burn's `AdamConfig` fields, without AMSGrad and clipping).
#[derive(Debug, Clone, Copy)]
pub struct FusedAdam {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
    /// L2 penalty added to the gradient (burn's `WeightDecayConfig::penalty`); 0 for none.
    pub weight_decay: f32,
}

impl FusedAdam {
    /// burn's default betas (0.9, 0.999), no weight decay.
    pub fn new(epsilon: f32) -> Self {
        FusedAdam {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon,
            weight_decay: 0.0,
        }
    }

    /// The optimiser for a whole module.
    pub fn init(self) -> ModuleOptimizer {
        ModuleOptimizer::from(self)
    }
}

/// The optimiser every trainer uses: [`FusedAdam`] with `epsilon`.
pub fn adam(epsilon: f32) -> ModuleOptimizer {
    FusedAdam::new(epsilon).init()
}

/// The per-step scalars of [`update`].
struct Constants {
    b1: f32,
    b2: f32,
    f1: f32,
    f2: f32,
    combined: f32,
    eps: f32,
    lr: f32,
    wd: f32,
}

/// One chunk of the step, in burn's order of operations. `FIRST`: no moments yet (burn starts
/// them at `g (1 - b)`, without a `0 b` term); `DECAY`: burn's `WeightDecay::transform`,
/// `p wd + g`, first.
#[inline]
fn update<const FIRST: bool, const DECAY: bool>(
    p: &mut [f32],
    m1: &mut [f32],
    m2: &mut [f32],
    g: &[f32],
    k: &Constants,
) {
    for (((p, m1), m2), &g) in p.iter_mut().zip(m1).zip(m2).zip(g) {
        let g = if DECAY { *p * k.wd + g } else { g };
        let (a, v) = if FIRST {
            (g * k.f1, (g * g) * k.f2)
        } else {
            (*m1 * k.b1 + g * k.f1, *m2 * k.b2 + (g * g) * k.f2)
        };
        *m1 = a;
        *m2 = v;
        *p -= ((a * k.combined) / (v.sqrt() + k.eps)) * k.lr;
    }
}

fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .try_into_vec::<f32>()
        .expect("FusedAdam: parameters, gradients and moments must be f32")
}

impl Optimizer for FusedAdam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let device = tensor.device();
        let shape = tensor.shape();
        let mut param = host(tensor);
        let grad = host(grad);
        let (b1, b2) = (self.beta_1, self.beta_2);
        let (f1, f2) = (1.0 - b1, 1.0 - b2);
        let (time, mut m1, mut m2, first) = match state {
            Some(s) => {
                let m = s.momentum;
                (m.time + 1, host(m.moment_1), host(m.moment_2), false)
            }
            None => (1, vec![0.0; grad.len()], vec![0.0; grad.len()], true),
        };
        let t = time as i32;
        let bc2_sqrt = (1.0 - b2.powi(t)).sqrt();
        let combined = bc2_sqrt / (1.0 - b1.powi(t));
        let eps = self.epsilon * bc2_sqrt;
        let lr = lr as f32;
        let k = Constants {
            b1,
            b2,
            f1,
            f2,
            combined,
            eps,
            lr,
            wd: self.weight_decay,
        };
        // Four loops, so that none tests `first` or the decay per element (and each vectorises).
        let update = match (first, k.wd > 0.0) {
            (true, false) => update::<true, false>,
            (true, true) => update::<true, true>,
            (false, false) => update::<false, false>,
            (false, true) => update::<false, true>,
        };
        param
            .par_chunks_mut(CHUNK)
            .zip(m1.par_chunks_mut(CHUNK))
            .zip(m2.par_chunks_mut(CHUNK))
            .zip(grad.par_chunks(CHUNK))
            .for_each(|(((p, m1), m2), g)| update(p, m1, m2, g, &k));
        let tensor_of =
            |v: Vec<f32>| Tensor::<D>::from_data(TensorData::new(v, shape.clone()), &device);
        let momentum = AdaptiveMomentumState::new(time, tensor_of(m1), tensor_of(m2));
        (tensor_of(param), Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum = state.momentum.to_device(device);
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::Module;
    use burn::nn::conv::{Conv2d, Conv2dConfig};
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::decay::WeightDecayConfig;
    use burn::optim::{AdamConfig, GradientsParams};
    use burn::tensor::Distribution;

    #[derive(Module, Debug)]
    struct Net {
        conv: Conv2d,
        fc: Linear,
    }

    fn loss(net: &Net, x: Tensor<4>) -> Tensor<1> {
        let y = net.conv.forward(x).flatten::<2>(1, 3);
        net.fc.forward(y).powf_scalar(2.0).sum()
    }

    fn bits(net: &Net) -> Vec<u32> {
        let mut out = Vec::new();
        for t in [
            net.conv.weight.val().flatten::<1>(0, 3),
            net.fc.weight.val().flatten::<1>(0, 1),
        ] {
            let v: Vec<f32> = t.into_data().try_into_vec().unwrap();
            out.extend(v.iter().map(|x| x.to_bits()));
        }
        out
    }

    /// Seeded weights: the caller holds `pam_infer::device_rng::lock()`.
    fn net(device: &Device) -> Net {
        device.seed(3);
        Net {
            conv: Conv2dConfig::new([2, 3], [3, 3]).init(device),
            fc: LinearConfig::new(3 * 4 * 4, 5).init(device),
        }
    }

    fn inputs(device: &Device, n: usize) -> Vec<Tensor<4>> {
        (0..n)
            .map(|_| Tensor::random([1, 2, 6, 6], Distribution::Normal(0.0, 1.0), device))
            .collect()
    }

    fn train(net: &mut Net, optim: &mut ModuleOptimizer, x: Tensor<4>, lr: f64) {
        let grads = GradientsParams::from_grads(loss(net, x).backward(), &*net);
        *net = optim.step(lr, net.clone(), grads);
    }

    /// Five steps of both optimisers from the same weights and inputs, the learning rate
    /// changed on the way (as a decay does): every weight the same to the bit.
    /// With and without weight decay.
    #[test]
    fn same_bits_as_burns_adam() {
        let _rng = pam_infer::device_rng::lock();
        let device = Device::flex().autodiff();
        for wd in [0.0, 0.05] {
            let start = net(&device);
            let (mut ours, mut theirs) = (start.clone(), start.clone());
            let mut ours_optim = FusedAdam {
                weight_decay: wd,
                ..FusedAdam::new(1e-8)
            }
            .init();
            let mut theirs_optim = AdamConfig::new()
                .with_epsilon(1e-8)
                .with_weight_decay((wd > 0.0).then(|| WeightDecayConfig::new(wd)))
                .init();
            for (k, x) in inputs(&device, 5).into_iter().enumerate() {
                let lr = if k < 3 { 1e-2 } else { 3e-3 };
                train(&mut ours, &mut ours_optim, x.clone(), lr);
                train(&mut theirs, &mut theirs_optim, x, lr);
                assert_eq!(bits(&ours), bits(&theirs), "weight decay {wd}, step {k}");
            }
            assert_ne!(bits(&ours), bits(&start), "the weights must have moved");
        }
    }

    /// A checkpoint of burn's Adam continues in ours (and the other way) as if never
    /// interrupted: the state is burn's `AdamState`.
    #[test]
    fn resumes_burns_adam_state_and_back() {
        let _rng = pam_infer::device_rng::lock();
        let device = Device::flex().autodiff();
        let dir = tempfile::tempdir().unwrap();
        // One start and one input set, cloned: other tests draw from the same generator.
        let start = net(&device);
        let xs = inputs(&device, 4);
        let mut reference = start.clone();
        let mut optim = AdamConfig::new().init();
        for x in &xs {
            train(&mut reference, &mut optim, x.clone(), 1e-2);
        }
        for (first, second) in [(true, false), (false, true)] {
            let make = |fused: bool| {
                if fused {
                    adam(1e-5)
                } else {
                    AdamConfig::new().init()
                }
            };
            let mut n = start.clone();
            let mut optim = make(first);
            for x in &xs[..2] {
                train(&mut n, &mut optim, x.clone(), 1e-2);
            }
            let path = dir.path().join(format!("optim-{first}.bpk"));
            optim.save(&path).unwrap();
            let mut optim = make(second).load(&path).unwrap();
            for x in &xs[2..] {
                train(&mut n, &mut optim, x.clone(), 1e-2);
            }
            let expected = if first {
                "fused then burn"
            } else {
                "burn then fused"
            };
            assert_eq!(bits(&n), bits(&reference), "{expected}");
        }
    }
}
