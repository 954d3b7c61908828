//! Stable parameter ids. burn draws every `ParamId` at random, and an optimiser's saved state
//! is keyed by those ids, so the state of one process would match nothing in the network the
//! next process builds. Deriving each id from the parameter's path makes a resumed run's Adam
//! moments land on the same tensors.

use burn::module::{ModuleMapper, Param, ParamId};
use burn::prelude::*;

/// FNV-1a, 64 bit: fixed across Rust releases, unlike `std`'s hasher.
fn fnv1a(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

struct PathIds<'a> {
    salt: &'a str,
    path: Vec<String>,
}

impl PathIds<'_> {
    fn id(&self) -> ParamId {
        let key = format!("{}:{}", self.salt, self.path.join("."));
        ParamId::from(fnv1a(key.into_bytes()))
    }
}

impl ModuleMapper for PathIds<'_> {
    fn enter_module(&mut self, name: &str, _container_type: &str) {
        self.path.push(name.to_string());
    }
    fn exit_module(&mut self, _name: &str, _container_type: &str) {
        self.path.pop();
    }
    fn map_float<const D: usize>(&mut self, param: Param<Tensor<D>>) -> Param<Tensor<D>> {
        let (_, value, mapper) = param.consume();
        Param::from_mapped_value(self.id(), value, mapper)
    }
    fn map_int<const D: usize>(&mut self, param: Param<Tensor<D, Int>>) -> Param<Tensor<D, Int>> {
        let (_, value, mapper) = param.consume();
        Param::from_mapped_value(self.id(), value, mapper)
    }
    fn map_bool<const D: usize>(
        &mut self,
        param: Param<Tensor<D, Bool>>,
    ) -> Param<Tensor<D, Bool>> {
        let (_, value, mapper) = param.consume();
        Param::from_mapped_value(self.id(), value, mapper)
    }
}

/// `module` with every parameter's id derived from `salt` (one per network of a run, e.g.
/// `"estimator"`) and the parameter's path. Values and training state are kept.
pub fn with_path_ids<M: Module>(module: M, salt: &str) -> M {
    module.map(&mut PathIds {
        salt,
        path: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::module::ModuleVisitor;
    use pam_infer::model::layers::PointwiseConfig;

    struct Ids(Vec<u64>);
    impl ModuleVisitor for Ids {
        fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
            self.0.push(param.id.val());
        }
    }
    fn ids<M: Module>(m: &M) -> Vec<u64> {
        let mut v = Ids(Vec::new());
        m.visit(&mut v);
        v.0
    }

    #[test]
    fn ids_follow_paths_not_chance() {
        let _rng = pam_infer::device_rng::lock();
        let device = Device::flex().autodiff();
        let a = with_path_ids(PointwiseConfig::new(3, 4).init(&device), "estimator");
        let b = with_path_ids(PointwiseConfig::new(3, 4).init(&device), "estimator");
        let c = with_path_ids(PointwiseConfig::new(3, 4).init(&device), "refiner");
        assert_eq!(ids(&a), ids(&b));
        assert_ne!(ids(&a), ids(&c));
        let all = ids(&a);
        assert_eq!(all.len(), 2);
        assert_ne!(all[0], all[1]);
        // Still trainable.
        assert!(a.weight.val().is_require_grad());
    }
}
