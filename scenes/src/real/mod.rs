//! Real RGB-D datasets in their own layouts, read into [`crate::AnnotatedFrame`]s, and the
//! alignment that puts YCB-Video's poses into the frame of the catalogue's YCB meshes.
//!
//! - [`ycbv`]: YCB-Video's native layout (`data/NNNN/XXXXXX-{color,depth,label}.png`,
//!   `meta.mat`, `models/<class>/points.xyz`), read with [`mat`] for the MATLAB files.
//! - [`linemod`]: DenseFusion's `Linemod_preprocessed` layout (`data/NN/{rgb,depth,mask}`,
//!   `gt.yml`, `info.yml`, `segnet_results`).
//! - [`align`]: rigid point-set alignment (ICP from principal-axis starts, Kabsch step).
//! - [`mesh_offset`]: the offset between a YCB mesh and its YCB-Video `points.xyz`, so a
//!   reader can express poses in the mesh frame ([`ycbv::PoseFrame::Mesh`]).
//!
//! LM-O and other BOP datasets are read by [`crate::bop`]. Units: millimetres everywhere in
//! the API; the YCB-Video files' metres are converted on reading.

pub mod align;
pub mod linemod;
pub mod mat;
pub mod mesh_offset;
pub mod ycbv;

pub use align::{AlignOptions, Alignment, NearestPoints, align, kabsch};
pub use linemod::{LinemodGt, LinemodObject, LinemodPreprocessed, MaskSource};
pub use mesh_offset::{MeshOffset, mesh_offset, ycbv_mesh_offsets};
pub use ycbv::{PoseFrame, YcbMeta, YcbVideo};
