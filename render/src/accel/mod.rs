//! Ray-scene intersection: one BVH per mesh (built once per run) and a small top level over
//! the instances of a scene (rebuilt per scene), both with `obvhs`.
//!
//! obvhs has no instancing, so the top level's leaf test transforms the ray into the
//! instance's model frame with the inverse rigid transform; a rigid transform keeps the ray
//! parameter `t`, so hits are comparable across instances. All lengths are millimetres.
//!
//! The path tracer's secondary rays, which go alone and in every direction, use a third
//! structure: [`WorldBvh`], one 4-wide tree over the scene's triangles placed in the world.

mod blas;
mod bvh4;
mod packet;
mod screen_bins;
mod tlas;
mod tri4;
mod world;

pub use blas::{Blas, LocalHit};
pub use packet::{LANES, PACKET_COLS, PACKET_ROWS, RayPacket, band_blocks};
pub use screen_bins::ScreenBins;
pub use tlas::{Hit, Instance, SceneAccel};
pub use world::WorldBvh;
