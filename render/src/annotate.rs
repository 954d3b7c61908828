//! Exact ground truth of one view: poses, amodal and visible masks, and BOP's gt_info.
//!
//! - `mask_visib` follows [`VisibilityRule`]: `exact` is where the centre ray's closest hit is
//!   the object (instance ids); `bop19` is bop_toolkit's rule on distance images, with the
//!   object's distance from tracing it alone and the scene's from the depth image as written.
//! - The amodal silhouette comes from tracing the object alone, pixel centre by pixel centre,
//!   inside its projected bounding box, on BOP's 3x canvas (the image in the middle), so
//!   `px_count_all` and `bbox_obj` include parts outside the image, as bop_toolkit computes
//!   them; `mask/` is that silhouette cropped to the image.
//! - `px_count_valid` counts silhouette pixels with non-zero *sensor* depth.

use image::GrayImage;
use rayon::prelude::*;
use scenes::Pose;
use scenes::bop::images::quantize_depth;
use scenes::bop::{DepthMm, GtEntry, GtInfo};
use scenes::preset::{Render, Visibility};

use crate::accel::{LANES, PACKET_ROWS, RayPacket, SceneAccel, band_blocks};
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

/// Which silhouette pixels are visible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VisibilityRule {
    /// The centre ray's closest hit is the object.
    Exact,
    /// bop_toolkit's `bop19` rule: visible where `dist_object - dist_scene <= delta_mm` (both
    /// rounded to `f32` before the difference, as numpy does) or where the scene's depth is
    /// missing. The scene's distance comes from the sensor depth as the 16-bit PNG stores it
    /// (`round(mm / depth_scale) * depth_scale`), so sensor noise and dropouts count.
    Bop19 { delta_mm: f32, depth_scale: f64 },
}

impl VisibilityRule {
    /// The rule a preset's `[render]` table asks for, with its camera's `depth_scale`.
    pub fn from_preset(render: &Render, depth_scale: f64) -> VisibilityRule {
        match render.visibility {
            Visibility::Exact => VisibilityRule::Exact,
            Visibility::Bop19 => VisibilityRule::Bop19 {
                delta_mm: render.visib_delta_mm as f32,
                depth_scale,
            },
        }
    }
}

/// bop_toolkit's `depth_im_to_dist_im_fast` for one pixel: the distance from the camera
/// centre to the point at z-depth `z_mm` behind pixel `(u, v)`, in `f64` with numpy's order
/// of operations.
pub fn depth_to_distance(k: &scenes::Intrinsics, u: u32, v: u32, z_mm: f32) -> f64 {
    let z = f64::from(z_mm);
    let x = (f64::from(u) - k.cx) * z * (1.0 / k.fx);
    let y = (f64::from(v) - k.cy) * z * (1.0 / k.fy);
    (x * x + y * y + z * z).sqrt()
}

/// The depth bop_toolkit reads back from the 16-bit PNG for a written depth of `mm`:
/// `f32(stored) * f32(depth_scale)`.
pub fn stored_depth_mm(mm: f32, depth_scale: f64) -> f32 {
    f32::from(quantize_depth(mm, depth_scale)) * depth_scale as f32
}

/// Annotates every target of a view. `sensor_depth_mm` is the depth that will be written
/// (noisy or exact): `px_count_valid` reads it, and so does the `bop19` visibility rule.
pub fn annotate_view(
    accel: &SceneAccel,
    camera: &Camera,
    gbuffer: &GBuffer,
    sensor_depth_mm: &DepthMm,
    targets: &[Target],
    visibility: VisibilityRule,
) -> scenes::Result<Vec<ObjectAnnotation>> {
    let (w, h) = (gbuffer.width, gbuffer.height);
    if sensor_depth_mm.dimensions() != (w, h) {
        return Err(scenes::Error::Invalid(format!(
            "annotate: sensor depth is {:?}, the G-buffer {w}x{h}",
            sensor_depth_mm.dimensions()
        )));
    }
    // The exact rule's visible masks in one pass over the instance ids; the bop19 rule reads
    // the silhouettes' own depth instead.
    let with_depth = matches!(visibility, VisibilityRule::Bop19 { .. });
    let mut visib: Vec<Vec<u32>> = vec![Vec::new(); targets.len()];
    if !with_depth {
        let mut slot = vec![usize::MAX; accel.instances().len()];
        for (j, t) in targets.iter().enumerate() {
            slot[t.instance] = j;
        }
        for (i, &inst) in gbuffer.instance.iter().enumerate() {
            if let Some(&j) = slot.get(inst as usize).filter(|&&j| j != usize::MAX) {
                visib[j].push(i as u32);
            }
        }
    }
    targets
        .par_iter()
        .zip(visib.into_par_iter())
        .map(|(t, closest)| {
            let sil = Silhouette::trace(accel, camera, gbuffer, t.instance, with_depth);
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
            let visible = match visibility {
                VisibilityRule::Exact => closest,
                VisibilityRule::Bop19 {
                    delta_mm,
                    depth_scale,
                } => sil.bop19_visible(camera, sensor_depth_mm, delta_mm, depth_scale),
            };
            let mut mask_visib = GrayImage::new(w, h);
            for &i in &visible {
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
    /// Per canvas pixel: 0 where the object is missed, its z-depth (mm) where it is hit and the
    /// depth was asked for (inside the image), `f32::INFINITY` where it is hit otherwise.
    t_mm: Vec<f32>,
}

impl Silhouette {
    /// Traces the silhouette; `with_depth` asks for the object's own depth at in-image pixels
    /// (a closest-hit ray instead of an any-hit one where the object is not the closest hit).
    fn trace(
        accel: &SceneAccel,
        camera: &Camera,
        gbuffer: &GBuffer,
        instance: usize,
        with_depth: bool,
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
                t_mm: Vec::new(),
            };
        }
        let cols = (u1 - u0 + 1) as usize;
        let c2w = camera.camera_to_world();
        let rows = (v1 - v0 + 1) as usize;
        let mut t_mm = vec![0f32; rows * cols];
        // Rays go in packets of up to one block of pixels, minus those where the object is
        // visible: there its silhouette and depth are the G-buffer's, without a ray.
        t_mm.par_chunks_mut(cols * PACKET_ROWS as usize)
            .enumerate()
            .for_each(|(band, out)| {
                let vb = v0 + (PACKET_ROWS as usize * band) as i64;
                let band_rows = out.len() / cols;
                // Blocks in the box's own pixel coordinates.
                for (_, block) in band_blocks(cols as u32, 0, band_rows as u32) {
                    let mut any = Packet::default();
                    let mut closest = Packet::default();
                    for (cu, dv) in block {
                        let (cu, dv) = (cu as usize, dv as usize);
                        let (u, v) = (u0 + cu as i64, vb + dv as i64);
                        let k = dv * cols + cu;
                        let in_image = u >= 0 && v >= 0 && u < w && v < h;
                        let g = in_image.then(|| gbuffer.index(u as u32, v as u32));
                        if let Some(g) = g.filter(|&g| gbuffer.instance[g] as usize == instance) {
                            out[k] = gbuffer.depth_mm[g];
                        } else {
                            let ray = camera.ray(&c2w, u as f64, v as f64);
                            if with_depth && in_image {
                                closest.push(k, ray);
                            } else {
                                any.push(k, ray);
                            }
                        }
                    }
                    if !any.rays.is_empty() {
                        let hit = accel.hits_instance_packet(instance, &RayPacket::new(&any.rays));
                        for (&k, &h) in any.slots.iter().zip(&hit).take(any.rays.len()) {
                            out[k] = if h { f32::INFINITY } else { 0.0 };
                        }
                    }
                    if !closest.rays.is_empty() {
                        let packet = RayPacket::new(&closest.rays);
                        let hit = accel.closest_on_packet(instance, &packet);
                        let n = closest.rays.len();
                        for (&k, h) in closest.slots.iter().zip(&hit).take(n) {
                            out[k] = h.map_or(0.0, |h| h.t);
                        }
                    }
                }
            });
        Silhouette { u0, v0, cols, t_mm }
    }

    /// The silhouette's pixels in image coordinates (may lie outside the image).
    fn pixels(&self) -> impl Iterator<Item = (i64, i64)> + '_ {
        self.t_mm
            .iter()
            .enumerate()
            .filter(|(_, t)| **t > 0.0)
            .map(|(i, _)| {
                (
                    self.u0 + (i % self.cols) as i64,
                    self.v0 + (i / self.cols) as i64,
                )
            })
    }

    /// The row-major image indices that bop_toolkit's `bop19` rule finds visible, increasing
    /// (the canvas is scanned row by row). Needs a silhouette traced `with_depth`.
    fn bop19_visible(
        &self,
        camera: &Camera,
        sensor_depth_mm: &DepthMm,
        delta_mm: f32,
        depth_scale: f64,
    ) -> Vec<u32> {
        let k = &camera.intrinsics;
        let (w, h) = (k.width as i64, k.height as i64);
        let mut visible = Vec::new();
        for (i, &t) in self.t_mm.iter().enumerate() {
            let (u, v) = (
                self.u0 + (i % self.cols) as i64,
                self.v0 + (i / self.cols) as i64,
            );
            if t <= 0.0 || u < 0 || v < 0 || u >= w || v >= h {
                continue;
            }
            debug_assert!(t.is_finite(), "bop19_visible needs the object's depth");
            let (u, v) = (u as u32, v as u32);
            let scene_mm = stored_depth_mm(sensor_depth_mm.get_pixel(u, v)[0], depth_scale);
            let d_object = depth_to_distance(k, u, v, t) as f32;
            let d_scene = depth_to_distance(k, u, v, scene_mm) as f32;
            if scene_mm == 0.0 || d_object - d_scene <= delta_mm {
                visible.push(v * k.width + u);
            }
        }
        visible
    }
}

/// Rays of one block that go to the same kind of query, with their output slots.
#[derive(Default)]
struct Packet {
    slots: [usize; LANES],
    rays: Vec<obvhs::ray::Ray>,
}

impl Packet {
    fn push(&mut self, slot: usize, ray: obvhs::ray::Ray) {
        self.slots[self.rays.len()] = slot;
        self.rays.push(ray);
    }
}
