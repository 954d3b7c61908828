//! Exact ground truth of one view: poses, amodal and visible masks, and BOP's gt_info.
//!
//! - `mask_visib` is where the centre ray's closest hit is the object (instance ids).
//! - The amodal silhouette comes from tracing the object alone, pixel centre by pixel centre,
//!   inside its projected bounding box, on BOP's 3x canvas (the image in the middle), so
//!   `px_count_all` and `bbox_obj` include parts outside the image, as bop_toolkit computes
//!   them; `mask/` is that silhouette cropped to the image.
//! - `px_count_valid` counts silhouette pixels with non-zero *sensor* depth.

use image::GrayImage;
use rayon::prelude::*;
use scenes::Pose;
use scenes::bop::{DepthMm, GtEntry, GtInfo};

use crate::accel::{LANES, PACKET_COLS, PACKET_ROWS, RayPacket, SceneAccel};
use crate::camera::Camera;
use crate::gbuffer::GBuffer;

/// Ground truth of one annotated object in one view.
pub struct ObjectAnnotation {
    pub gt: GtEntry,
    pub info: GtInfo,
    /// Amodal mask cropped to the image, 0 or 255.
    pub mask: GrayImage,
    /// Visible mask, 0 or 255.
    pub mask_visib: GrayImage,
}

/// One annotated object: its instance index in the scene and its BOP id and pose.
#[derive(Debug, Clone, Copy)]
pub struct Target {
    pub instance: usize,
    pub obj_id: u32,
    /// Model-to-world pose (mm).
    pub model_to_world: Pose,
}

/// Annotates every target of a view. `sensor_depth_mm` is the depth that will be written
/// (noisy or exact), which only `px_count_valid` reads.
pub fn annotate_view(
    accel: &SceneAccel,
    camera: &Camera,
    gbuffer: &GBuffer,
    sensor_depth_mm: &DepthMm,
    targets: &[Target],
) -> scenes::Result<Vec<ObjectAnnotation>> {
    let (w, h) = (gbuffer.width, gbuffer.height);
    if sensor_depth_mm.dimensions() != (w, h) {
        return Err(scenes::Error::Invalid(format!(
            "annotate: sensor depth is {:?}, the G-buffer {w}x{h}",
            sensor_depth_mm.dimensions()
        )));
    }
    // All visible masks in one pass over the instance ids.
    let mut slot = vec![usize::MAX; accel.instances().len()];
    for (j, t) in targets.iter().enumerate() {
        slot[t.instance] = j;
    }
    let mut visib: Vec<Vec<u32>> = vec![Vec::new(); targets.len()];
    for (i, &inst) in gbuffer.instance.iter().enumerate() {
        if let Some(&j) = slot.get(inst as usize).filter(|&&j| j != usize::MAX) {
            visib[j].push(i as u32);
        }
    }
    targets
        .par_iter()
        .zip(visib.par_iter())
        .map(|(t, visible)| {
            let sil = Silhouette::trace(accel, camera, gbuffer, t.instance);
            let mut mask = GrayImage::new(w, h);
            let mut valid = 0u64;
            let mut silhouette_px = Vec::new();
            for (u, v) in sil.pixels() {
                if u >= 0 && v >= 0 && (u as u32) < w && (v as u32) < h {
                    mask.put_pixel(u as u32, v as u32, image::Luma([255]));
                    if sensor_depth_mm.get_pixel(u as u32, v as u32)[0] > 0.0 {
                        valid += 1;
                    }
                }
                silhouette_px.push((u as i32, v as i32));
            }
            let mut mask_visib = GrayImage::new(w, h);
            for &i in visible {
                mask_visib.as_mut()[i as usize] = 255;
            }
            let visible_px: Vec<(i32, i32)> = visible
                .iter()
                .map(|&i| ((i % w) as i32, (i / w) as i32))
                .collect();
            let info = GtInfo::from_pixels(&silhouette_px, &visible_px, valid);
            let gt = GtEntry {
                obj_id: t.obj_id,
                pose: camera.world_to_camera.compose(&t.model_to_world),
            };
            Ok(ObjectAnnotation {
                gt,
                info,
                mask,
                mask_visib,
            })
        })
        .collect()
}

/// An object's silhouette alone, traced inside its projected box and clipped to BOP's 3x
/// canvas (`[-w, 2w) x [-h, 2h)` in image pixel coordinates).
struct Silhouette {
    u0: i64,
    v0: i64,
    cols: usize,
    hits: Vec<bool>,
}

impl Silhouette {
    fn trace(
        accel: &SceneAccel,
        camera: &Camera,
        gbuffer: &GBuffer,
        instance: usize,
    ) -> Silhouette {
        let k = &camera.intrinsics;
        let (w, h) = (k.width as i64, k.height as i64);
        // The 3x canvas, narrowed to the projected box when the box is in front of the camera.
        let (mut u0, mut v0, mut u1, mut v1) = (-w, -h, 2 * w - 1, 2 * h - 1);
        if let Some(b) = camera.project_box(&accel.world_bounds(instance)) {
            (u0, v0, u1, v1) = (u0.max(b.u0), v0.max(b.v0), u1.min(b.u1), v1.min(b.v1));
        }
        if u0 > u1 || v0 > v1 {
            return Silhouette {
                u0,
                v0,
                cols: 0,
                hits: Vec::new(),
            };
        }
        let cols = (u1 - u0 + 1) as usize;
        let c2w = camera.camera_to_world();
        let rows = (v1 - v0 + 1) as usize;
        let mut hits = vec![false; rows * cols];
        // Rays go in packets of up to one block of pixels, minus those where the object is visible:
        // there its silhouette is known without a ray.
        hits.par_chunks_mut(cols * PACKET_ROWS as usize)
            .enumerate()
            .for_each(|(band, out)| {
                let vb = v0 + (PACKET_ROWS as usize * band) as i64;
                let band_rows = out.len() / cols;
                for cu in (0..cols).step_by(PACKET_COLS as usize) {
                    let mut slots = [0usize; LANES];
                    let mut rays = Vec::with_capacity(LANES);
                    for dv in 0..band_rows {
                        for du in 0..(PACKET_COLS as usize).min(cols - cu) {
                            let (u, v) = (u0 + (cu + du) as i64, vb + dv as i64);
                            let k = dv * cols + cu + du;
                            let in_image = u >= 0 && v >= 0 && u < w && v < h;
                            if in_image
                                && gbuffer.instance[gbuffer.index(u as u32, v as u32)] as usize
                                    == instance
                            {
                                out[k] = true;
                            } else {
                                slots[rays.len()] = k;
                                rays.push(camera.ray(&c2w, u as f64, v as f64));
                            }
                        }
                    }
                    if !rays.is_empty() {
                        let hit = accel.hits_instance_packet(instance, &RayPacket::new(&rays));
                        for (&k, &h) in slots.iter().zip(&hit).take(rays.len()) {
                            out[k] = h;
                        }
                    }
                }
            });
        Silhouette { u0, v0, cols, hits }
    }

    /// The silhouette's pixels in image coordinates (may lie outside the image).
    fn pixels(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        self.hits
            .iter()
            .enumerate()
            .filter(|(_, h)| **h)
            .map(|(i, _)| {
                (
                    self.u0 + (i % self.cols) as i64,
                    self.v0 + (i / self.cols) as i64,
                )
            })
    }
}
