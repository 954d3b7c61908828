//! Exact ground truth of one view: poses, amodal and visible masks, and BOP's gt_info.
//!
//! - `mask_visib` is where the centre ray's closest hit is the object (instance ids).
//! - The amodal silhouette comes from tracing the object alone, pixel centre by pixel centre,
//!   inside its projected bounding box, on BOP's 3x canvas (the image in the middle), so
//!   `px_count_all` and `bbox_obj` include parts outside the image, as bop_toolkit computes
//!   them; `mask/` is that silhouette cropped to the image.
//! - `px_count_valid` counts silhouette pixels with non-zero *sensor* depth.

use glam::Vec3A;
use image::GrayImage;
use rayon::prelude::*;
use scenes::Pose;
use scenes::bop::{DepthMm, GtEntry, GtInfo};

use crate::accel::SceneAccel;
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
    targets
        .par_iter()
        .map(|t| {
            let canvas = silhouette_on_canvas(accel, camera, t.instance);
            let mask = GrayImage::from_fn(w, h, |x, y| canvas.get_pixel(x + w, y + h).to_owned());
            let mask_visib = GrayImage::from_fn(w, h, |x, y| {
                let inst = gbuffer.instance[gbuffer.index(x, y)];
                image::Luma([if inst as usize == t.instance { 255 } else { 0 }])
            });
            let info = GtInfo::compute(&canvas, (w, h), &mask_visib, sensor_depth_mm)?;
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

/// The object's silhouette alone on a `3w x 3h` canvas whose middle third is the image.
fn silhouette_on_canvas(accel: &SceneAccel, camera: &Camera, instance: usize) -> GrayImage {
    let bounds_world = accel.world_bounds(instance);
    let k = &camera.intrinsics;
    let (w, h) = (k.width as i64, k.height as i64);
    let mut canvas = GrayImage::new(3 * k.width, 3 * k.height);
    // Pixel range of the projected box, in image coordinates, clipped to the canvas.
    let (mut u0, mut v0, mut u1, mut v1) = (-w, -h, 2 * w - 1, 2 * h - 1);
    let w2c = &camera.world_to_camera;
    let corners: Vec<_> = (0..8)
        .map(|i| {
            let p = Vec3A::new(
                if i & 1 == 0 {
                    bounds_world.min.x
                } else {
                    bounds_world.max.x
                },
                if i & 2 == 0 {
                    bounds_world.min.y
                } else {
                    bounds_world.max.y
                },
                if i & 4 == 0 {
                    bounds_world.min.z
                } else {
                    bounds_world.max.z
                },
            );
            w2c.transform_point(glam::DVec3::new(p.x as f64, p.y as f64, p.z as f64))
        })
        .collect();
    if corners.iter().all(|c| c.z > 0.0) {
        let uv: Vec<_> = corners.iter().filter_map(|c| k.project(*c)).collect();
        let fold = |f: fn(f64, f64) -> f64, init: f64, sel: fn(&glam::DVec2) -> f64| {
            uv.iter().map(sel).fold(init, f)
        };
        u0 = u0.max(fold(f64::min, f64::INFINITY, |p| p.x).floor() as i64);
        v0 = v0.max(fold(f64::min, f64::INFINITY, |p| p.y).floor() as i64);
        u1 = u1.min(fold(f64::max, f64::NEG_INFINITY, |p| p.x).ceil() as i64);
        v1 = v1.min(fold(f64::max, f64::NEG_INFINITY, |p| p.y).ceil() as i64);
    }
    if u0 > u1 || v0 > v1 {
        return canvas;
    }
    let c2w = camera.camera_to_world();
    let rows: Vec<(i64, Vec<bool>)> = (v0..=v1)
        .into_par_iter()
        .map(|v| {
            let row = (u0..=u1)
                .map(|u| {
                    accel
                        .closest_on(instance, &camera.ray(&c2w, u as f64, v as f64))
                        .is_some()
                })
                .collect();
            (v, row)
        })
        .collect();
    for (v, row) in rows {
        for (j, hit) in row.into_iter().enumerate() {
            if hit {
                let (x, y) = ((u0 + j as i64 + w) as u32, (v + h) as u32);
                canvas.put_pixel(x, y, image::Luma([255]));
            }
        }
    }
    canvas
}
