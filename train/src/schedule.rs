//! DenseFusion's schedule (`tools/train.py`): the learning rate and the confidence weight `w` decay
//! once when the best validation distance first falls below `decay_margin` (or, for runs too
//! short to reach it, after a given epoch), and training moves
//! from the estimator to the refiner once it first falls below `refine_margin`.
//!
//! The state is plain data, saved with every checkpoint, so a resumed run takes the same
//! decisions as an uninterrupted one.
//!
//! [`cosine_annealing`] is the half-cosine rate the classification and segmentation runs share.

use serde::{Deserialize, Serialize};

/// A learning rate annealed along a half cosine (SGDR without restarts, Loshchilov and Hutter
/// 2017; PyTorch's `CosineAnnealingLR`): `min + (base - min) (1 + cos(pi t)) / 2` at progress
/// `t`, so `base` at 0 and `min` at 1.
pub fn cosine_annealing(base: f64, min: f64, progress: f64) -> f64 {
    min + (base - min) * (1.0 + (std::f64::consts::PI * progress).cos()) / 2.0
}

/// Which network is being fitted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The estimator learns; the refiner waits.
    Estimator,
    /// The estimator is frozen (eval mode) and the refiner learns on its outputs.
    Refiner,
}

/// The margins and rates the schedule follows (a view of the training config).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScheduleRule {
    pub decay_margin_m: f64,
    /// Decay after this epoch (1-based) at the latest, margin reached or not.
    pub decay_after_epoch: Option<usize>,
    pub refine_margin_m: f64,
    pub lr_rate: f64,
    pub w_rate: f64,
    /// Whether the refiner is trained at all; without it the run stays in the estimator phase.
    pub train_refiner: bool,
}

/// What one validation changed, for the log and for the trainer (which must rebuild its
/// optimiser on a decay or a phase change, as DenseFusion does).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Transition {
    /// This validation is the best so far.
    pub improved: bool,
    /// The learning rate and `w` were just decayed.
    pub decayed: bool,
    /// Training just moved to the refiner.
    pub started_refining: bool,
}

/// The schedule's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    pub phase: Phase,
    pub learning_rate: f64,
    pub w: f64,
    /// The best mean validation distance so far, metres (`None` before the first; JSON has no
    /// infinity).
    pub best_distance_m: Option<f64>,
    pub decayed: bool,
}

impl Schedule {
    /// The state at the start of a run.
    pub fn new(learning_rate: f64, w: f64) -> Self {
        Schedule {
            phase: Phase::Estimator,
            learning_rate,
            w,
            best_distance_m: None,
            decayed: false,
        }
    }

    /// Takes epoch `epoch`'s (1-based) mean validation distance (metres), in DenseFusion's
    /// order: the best model is updated, then the decay is checked, then the refine start.
    pub fn observe(&mut self, distance_m: f64, epoch: usize, rule: &ScheduleRule) -> Transition {
        let mut t = Transition::default();
        if distance_m.is_finite() && self.best_distance_m.is_none_or(|b| distance_m <= b) {
            self.best_distance_m = Some(distance_m);
            t.improved = true;
        }
        let best = self.best_distance_m.unwrap_or(f64::INFINITY);
        let due = rule.decay_after_epoch.is_some_and(|e| epoch >= e);
        if (best < rule.decay_margin_m || due) && !self.decayed {
            self.decayed = true;
            self.learning_rate *= rule.lr_rate;
            self.w *= rule.w_rate;
            t.decayed = true;
        }
        if rule.train_refiner && best < rule.refine_margin_m && self.phase == Phase::Estimator {
            self.phase = Phase::Refiner;
            t.started_refining = true;
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const RULE: ScheduleRule = ScheduleRule {
        decay_margin_m: 0.016,
        decay_after_epoch: None,
        refine_margin_m: 0.013,
        lr_rate: 0.3,
        w_rate: 0.3,
        train_refiner: true,
    };

    #[test]
    fn decays_once_then_refines() {
        let mut s = Schedule::new(1e-4, 0.015);
        assert_eq!(
            s.observe(0.05, 1, &RULE),
            Transition {
                improved: true,
                ..Default::default()
            }
        );
        // A worse epoch changes nothing.
        assert_eq!(s.observe(0.06, 1, &RULE), Transition::default());
        assert_eq!(s.best_distance_m, Some(0.05));
        let t = s.observe(0.015, 1, &RULE);
        assert!(t.improved && t.decayed && !t.started_refining);
        assert!((s.learning_rate - 3e-5).abs() < 1e-15);
        assert!((s.w - 0.0045).abs() < 1e-15);
        // Below the decay margin again: no second decay.
        let t = s.observe(0.0145, 1, &RULE);
        assert!(t.improved && !t.decayed);
        assert!((s.learning_rate - 3e-5).abs() < 1e-15);
        let t = s.observe(0.0129, 1, &RULE);
        assert!(t.started_refining);
        assert_eq!(s.phase, Phase::Refiner);
        assert!(!s.observe(0.001, 1, &RULE).started_refining);
    }

    #[test]
    fn one_epoch_below_both_margins_decays_and_refines() {
        let mut s = Schedule::new(1e-4, 0.015);
        let t = s.observe(0.01, 1, &RULE);
        assert!(t.improved && t.decayed && t.started_refining);
    }

    #[test]
    fn without_refiner_stays_in_estimator_phase() {
        let rule = ScheduleRule {
            train_refiner: false,
            ..RULE
        };
        let mut s = Schedule::new(1e-4, 0.015);
        s.observe(0.001, 1, &rule);
        assert_eq!(s.phase, Phase::Estimator);
        assert!(s.decayed);
    }

    #[test]
    fn a_decay_epoch_decays_once_without_the_margin() {
        let rule = ScheduleRule {
            decay_after_epoch: Some(3),
            ..RULE
        };
        let mut s = Schedule::new(1e-3, 0.015);
        assert!(!s.observe(0.06, 2, &rule).decayed);
        let t = s.observe(0.05, 3, &rule);
        assert!(t.decayed && !t.started_refining);
        assert!((s.learning_rate - 3e-4).abs() < 1e-15);
        assert!(!s.observe(0.04, 4, &rule).decayed);
        assert!((s.learning_rate - 3e-4).abs() < 1e-15);
    }

    #[test]
    fn non_finite_distance_is_never_best() {
        let mut s = Schedule::new(1e-4, 0.015);
        assert!(!s.observe(f64::NAN, 1, &RULE).improved);
        assert_eq!(s.best_distance_m, None);
    }
}
