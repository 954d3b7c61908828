//! Hand-built frames of cubes seen face-on, with masks and depth computed here, and the
//! catalogue and object table of those cubes.
//!
//! Every cube is turned about the camera's optical axis only, so its face nearest the camera
//! is a square at constant depth `t_z - half side`: a pixel belongs to it when its ray at that
//! depth, taken back into the cube's frame, falls inside the square. The nearest face wins.

use std::sync::Arc;

use image::{GrayImage, Luma, Rgb, RgbImage};
use pam_train::data::{FrameList, ObjectTable};
use scenes::bop::DepthMm;
use scenes::glam::{DMat3, DVec3, Vec3};
use scenes::{AnnotatedFrame, AnnotatedObject, Catalogue, Intrinsics, Mesh, ObjectModel, Pose};

/// Side of every cube, mm.
pub const SIDE_MM: f64 = 60.0;
/// Depth of the wall behind the cubes, mm.
pub const WALL_MM: f32 = 800.0;

pub const K: Intrinsics = Intrinsics {
    fx: 200.0,
    fy: 200.0,
    cx: 80.0,
    cy: 60.0,
    width: 160,
    height: 120,
};

/// One cube: its object id, its turn about the optical axis and its centre in mm.
#[derive(Debug, Clone, Copy)]
pub struct Cube {
    pub obj_id: u32,
    pub angle_deg: f64,
    pub t_mm: [f64; 3],
}

impl Cube {
    pub fn rotation(&self) -> DMat3 {
        DMat3::from_rotation_z(self.angle_deg.to_radians())
    }

    pub fn pose(&self) -> Pose {
        Pose::new(self.rotation(), DVec3::from(self.t_mm))
    }

    /// Depth of the face nearest the camera at pixel (u, v), if the pixel sees it.
    pub fn face_depth(&self, u: u32, v: u32) -> Option<f64> {
        let z = self.t_mm[2] - SIDE_MM / 2.0;
        let ray = DVec3::new(
            (f64::from(u) - K.cx) * z / K.fx,
            (f64::from(v) - K.cy) * z / K.fy,
            z,
        );
        let local = self.rotation().transpose() * (ray - DVec3::from(self.t_mm));
        let h = SIDE_MM / 2.0;
        (local.x.abs() <= h && local.y.abs() <= h).then_some(z)
    }
}

/// The colour every test frame has at pixel (u, v).
pub fn colour(u: u32, v: u32) -> [u8; 3] {
    [
        (u % 256) as u8,
        ((2 * v) % 256) as u8,
        ((u + v) % 256) as u8,
    ]
}

/// A frame of `cubes` (instances in that order) in front of a wall at [`WALL_MM`], coloured
/// with [`colour`].
pub fn cube_frame(name: &str, cubes: &[Cube]) -> AnnotatedFrame {
    let (w, h) = (K.width, K.height);
    let mut depth = DepthMm::from_pixel(w, h, Luma([WALL_MM]));
    let mut masks = vec![GrayImage::new(w, h); cubes.len()];
    for v in 0..h {
        for u in 0..w {
            let nearest = cubes
                .iter()
                .enumerate()
                .filter_map(|(i, c)| c.face_depth(u, v).map(|z| (i, z)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((i, z)) = nearest {
                masks[i].put_pixel(u, v, Luma([255]));
                depth.put_pixel(u, v, Luma([z as f32]));
            }
        }
    }
    let rgb = RgbImage::from_fn(w, h, |u, v| Rgb(colour(u, v)));
    AnnotatedFrame {
        source: name.to_string(),
        rgb,
        depth_mm: depth,
        intrinsics: K,
        objects: cubes
            .iter()
            .zip(masks)
            .map(|(c, mask_visib)| AnnotatedObject {
                obj_id: c.obj_id,
                pose: c.pose(),
                mask_visib,
                bbox_xywh: None,
            })
            .collect(),
    }
}

/// The cube of the single-object tests: turned 30 degrees, right of and above the centre.
pub const ONE: Cube = Cube {
    obj_id: 1,
    angle_deg: 30.0,
    t_mm: [20.0, -10.0, 500.0],
};

/// A cube mesh of side [`SIDE_MM`] centred on the origin, mm, outward triangles.
pub fn cube_mesh() -> Mesh {
    let h = (SIDE_MM / 2.0) as f32;
    let positions = (0..8)
        .map(|i| {
            let c = |bit: u32| if i & bit != 0 { h } else { -h };
            Vec3::new(c(1), c(2), c(4))
        })
        .collect();
    let triangles = vec![
        [0, 2, 3],
        [0, 3, 1], // z = -h
        [4, 5, 7],
        [4, 7, 6], // z = +h
        [0, 1, 5],
        [0, 5, 4], // y = -h
        [2, 6, 7],
        [2, 7, 3], // y = +h
        [0, 4, 6],
        [0, 6, 2], // x = -h
        [1, 3, 7],
        [1, 7, 5], // x = +h
    ];
    Mesh {
        positions,
        triangles,
        ..Default::default()
    }
}

/// Cubes with ids 1, 2 and 3.
pub fn catalogue() -> Catalogue {
    Catalogue::from_models(
        (1..=3)
            .map(|id| ObjectModel::new(id, format!("cube{id}"), cube_mesh()))
            .collect(),
    )
    .unwrap()
}

/// Objects 1 and 2 (classes 0 and 1), 1024 points each.
pub fn table() -> Arc<ObjectTable> {
    Arc::new(ObjectTable::from_catalogue(&catalogue(), &[1, 2], 1024, 7).unwrap())
}

/// Frames of two cubes (ids 1 and 2) at positions that change with `i`.
pub fn two_cube_frames(n: usize) -> FrameList {
    let frames = (0..n)
        .map(|i| {
            let s = i as f64;
            cube_frame(
                &format!("frame{i}"),
                &[
                    Cube {
                        obj_id: 1,
                        angle_deg: 10.0 * s,
                        t_mm: [-60.0 + 5.0 * s, -20.0, 520.0],
                    },
                    Cube {
                        obj_id: 2,
                        angle_deg: -15.0 * s,
                        t_mm: [70.0 - 4.0 * s, 25.0, 560.0],
                    },
                ],
            )
        })
        .collect();
    FrameList {
        name: "cubes".into(),
        frames,
    }
}

/// The f32 bits of a sample's float fields, for byte-for-byte comparisons.
pub fn bits(s: &pam_train::data::PoseSample) -> Vec<u32> {
    let flat = |p: &[[f32; 3]]| p.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut out: Vec<u32> = s.image.iter().map(|x| x.to_bits()).collect();
    out.extend(s.choose.iter().copied());
    out.extend(flat(&s.points_m));
    out.extend(flat(&s.model_points_m));
    out.extend(flat(&s.target_m));
    out
}
