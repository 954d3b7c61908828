//! Convolution kernels for burn's flex backend, beside the networks whose forward routes to
//! them: the nine-tap products of 3x3 convolutions ([`taps`]), which inference uses, and,
//! with the `autodiff` feature (the train crate turns it on), a same-size 3x3 convolution
//! with its own backward ([`conv_grad`]: im2col products on small maps in [`conv_im2col`],
//! tap products on larger ones).
//!
//! The training half lives here rather than in the train crate because the forward and its
//! backward must compute the same sums: `model::conv::conv2d` decides per call which kernel
//! runs, and every other backend keeps burn's own convolution and backward.

#[cfg(all(feature = "autodiff", feature = "flex"))]
pub mod conv_grad;
#[cfg(all(feature = "autodiff", feature = "flex"))]
pub mod conv_im2col;
pub mod taps;
