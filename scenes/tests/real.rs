//! The real-data readers (YCB-Video native, DenseFusion's `Linemod_preprocessed`) against the
//! frames in `shared/real` (values read independently with scipy / PIL / PyYAML and written
//! here as constants), poses checked against the pixels, the rigid alignment of the YCB
//! meshes with YCB-Video's points.xyz, and bad input. The cases live in the submodules
//! beside this file.

mod common;
mod real {
    pub mod align;
    pub mod bad_input;
    pub mod linemod;
    pub mod mat_writer;
    pub mod support;
    pub mod ycbv;
}
