//! `pam_train::loss`: DenseFusion's estimator and refiner losses, their rotation and
//! nearest-neighbour matching, against independent host computations, finite differences and
//! PyTorch DenseFusion.

mod common;
mod densefusion;
mod gradients;
mod nearest;
mod reference;
mod rotation;
mod symmetry;
mod values;
