//! Primary rays without the top level: per screen tile, the instances whose projected boxes
//! cover it, nearest first.
//!
//! Camera rays through one tile are coherent, and a tile typically overlaps the support plus
//! one to three objects. Walking that short list, nearest box first, and stopping when the next
//! box lies behind the best hit (ray parameter = z-depth, so a box's nearest z bounds its hits)
//! skips the top-level traversal and most instance visits. Results are identical to
//! [`SceneAccel::closest`]: the same instances are tested, only in another order.

use obvhs::ray::Ray;

use super::{Hit, LANES, RayPacket, SceneAccel};
use crate::camera::Camera;

/// Tile side in pixels.
const TILE: u32 = 16;
// A packet's pixel block must lie inside one tile.
const _: () =
    assert!(TILE.is_multiple_of(super::PACKET_COLS) && TILE.is_multiple_of(super::PACKET_ROWS));

/// Per-tile candidate lists for one camera.
pub struct ScreenBins {
    tiles_x: u32,
    /// `(instance, z_near mm)` per tile, sorted by `z_near`.
    bins: Vec<Vec<(u32, f32)>>,
}

impl ScreenBins {
    pub fn new(accel: &SceneAccel, camera: &Camera) -> ScreenBins {
        let (w, h) = (camera.intrinsics.width, camera.intrinsics.height);
        let tiles_x = w.div_ceil(TILE);
        let tiles_y = h.div_ceil(TILE);
        let mut bins = vec![Vec::new(); (tiles_x * tiles_y) as usize];
        for i in 0..accel.instances().len() {
            let (tx0, ty0, tx1, ty1, z) = match camera.project_box(&accel.world_bounds(i)) {
                Some(b) => {
                    if b.u1 < 0 || b.v1 < 0 || b.u0 >= w as i64 || b.v0 >= h as i64 {
                        continue;
                    }
                    let t = |p: i64, n: u32| (p.clamp(0, n as i64 - 1) as u32) / TILE;
                    (t(b.u0, w), t(b.v0, h), t(b.u1, w), t(b.v1, h), b.z_near)
                }
                // Partly behind the camera: it may cover any tile, from depth 0.
                None => (0, 0, tiles_x - 1, tiles_y - 1, 0.0),
            };
            for ty in ty0..=ty1 {
                for tx in tx0..=tx1 {
                    bins[(ty * tiles_x + tx) as usize].push((i as u32, z));
                }
            }
        }
        for b in &mut bins {
            b.sort_by(|a, c| a.1.total_cmp(&c.1).then(a.0.cmp(&c.0)));
        }
        ScreenBins { tiles_x, bins }
    }

    /// The closest hit of camera ray `ray` through pixel `(u, v)`.
    pub fn closest(&self, accel: &SceneAccel, u: u32, v: u32, ray: &Ray) -> Option<Hit> {
        let bin = &self.bins[((v / TILE) * self.tiles_x + u / TILE) as usize];
        let mut best: Option<Hit> = None;
        let mut r = *ray;
        for &(inst, z_near) in bin {
            if z_near > r.tmax {
                break;
            }
            if let Some(h) = accel.closest_on(inst as usize, &r)
                && h.t < r.tmax
            {
                r.tmax = h.t;
                best = Some(h);
            }
        }
        best
    }

    /// [`ScreenBins::closest`] for a packet of camera rays whose pixels all lie in the tile of
    /// pixel `(u, v)`, in one traversal per candidate instance.
    pub fn closest_packet(
        &self,
        accel: &SceneAccel,
        u: u32,
        v: u32,
        packet: &RayPacket,
    ) -> [Option<Hit>; LANES] {
        let bin = &self.bins[((v / TILE) * self.tiles_x + u / TILE) as usize];
        let mut best: [Option<Hit>; LANES] = [None; LANES];
        let mut p = *packet;
        for &(inst, z_near) in bin {
            let farthest = (0..LANES)
                .filter(|&i| p.active[i])
                .map(|i| p.tmax[i])
                .fold(f32::NEG_INFINITY, f32::max);
            if z_near > farthest {
                break;
            }
            let hits = accel.closest_on_packet(inst as usize, &p);
            for (i, h) in hits.into_iter().enumerate() {
                if let Some(h) = h
                    && h.t < p.tmax[i]
                {
                    p.tmax[i] = h.t;
                    best[i] = Some(h);
                }
            }
        }
        best
    }
}
