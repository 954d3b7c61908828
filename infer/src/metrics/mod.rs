//! Pose metrics, in f64 and millimetres: ADD and ADD-S ([`distance`]) and the LineMod and
//! YCB-Video protocols built on them ([`protocol`]).
//!
//! The distances follow bop_toolkit's `pose_error.add` / `pose_error.adi`; the protocols
//! follow DenseFusion's `eval_linemod.py` and YCB_Video_toolbox's `evaluate_poses_keyframe.m`
//! (see each module for the exact rules and where they differ from those scripts).

pub mod distance;
pub mod protocol;

pub use distance::{ModelPoints, add, adi};
pub use protocol::{
    LINEMOD_DIAMETER_FRACTION, ProtocolScores, VOCAP_MAX_MM, YCB_ADI_THRESHOLD_MM,
    linemod_accuracy_pct, linemod_passes, share_below_pct, vocap_auc, vocap_auc_pct,
};
