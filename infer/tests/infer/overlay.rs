//! Pose overlays: a box model with a known pose colours its projected corners and leaves the
//! pixels away from it untouched; clipping at the near plane and the image border.

use image::{Rgb, RgbImage};
use pam_infer::overlay::{
    OverlayItem, OverlayOptions, PoseStyle, clip_to_near_plane, clip_to_rect, draw_overlay,
    object_colour,
};
use scenes::glam::{DMat3, DVec2, DVec3, Vec3};
use scenes::{Intrinsics, Mesh, ObjectModel, Pose};

const K: Intrinsics = Intrinsics {
    fx: 500.0,
    fy: 500.0,
    cx: 31.5,
    cy: 31.5,
    width: 64,
    height: 64,
};

/// A 20 mm cube centred at the origin (its 8 corners are its vertices).
fn cube(id: u32) -> ObjectModel {
    let positions = (0..8)
        .map(|i| {
            let c = |bit: i32| if i & bit != 0 { 10.0 } else { -10.0 };
            Vec3::new(c(1), c(2), c(4))
        })
        .collect();
    let mesh = Mesh {
        positions,
        triangles: vec![[0, 1, 3], [0, 3, 2], [4, 7, 5], [4, 6, 7]],
        ..Default::default()
    };
    ObjectModel::new(id, "cube", mesh)
}

/// The pixel a camera-frame point (mm) lands on, computed here from the pinhole formula.
fn pixel(p: DVec3) -> (u32, u32) {
    let u = K.fx * p.x / p.z + K.cx;
    let v = K.fy * p.y / p.z + K.cy;
    (u.round() as u32, v.round() as u32)
}

#[test]
fn box_corners_are_coloured_and_far_pixels_untouched() {
    let model = cube(3);
    let pose = Pose::new(DMat3::IDENTITY, DVec3::new(0.0, 0.0, 500.0));
    let background = Rgb([10, 20, 30]);
    let rgb = RgbImage::from_pixel(64, 64, background);
    let colour = object_colour(3);
    assert_ne!(colour, background);
    for points in [0, 500] {
        let opts = OverlayOptions {
            points_per_object: points,
            ..Default::default()
        };
        let item = OverlayItem {
            model: &model,
            pose,
            style: PoseStyle::Estimate,
        };
        let out = draw_overlay(&rgb, &K, &[item], &opts);
        // Front corners at z = 490 mm (u = 31.5 +- 10.2 -> 21 and 42), back at 510 (22, 41).
        for z in [-10.0, 10.0] {
            for x in [-10.0, 10.0] {
                for y in [-10.0, 10.0] {
                    let (u, v) = pixel(DVec3::new(x, y, 500.0 + z));
                    assert_eq!(
                        *out.get_pixel(u, v),
                        colour,
                        "corner ({x}, {y}, {z}) at {u},{v}"
                    );
                }
            }
        }
        // The middle of the front top edge (v = 21) is on the box outline.
        assert_eq!(*out.get_pixel(31, 21), colour);
        // Inside the outline (the projected centre) and far outside it: untouched.
        for (u, v) in [(31, 31), (28, 35), (0, 0), (63, 63), (5, 50), (50, 5)] {
            assert_eq!(*out.get_pixel(u, v), background, "{u},{v}");
        }
        // Nothing but the object's colour was drawn.
        assert!(out.pixels().all(|p| *p == background || *p == colour));
    }
}

#[test]
fn ground_truth_is_drawn_lighter_and_under_the_estimate() {
    let model = cube(1);
    let pose = Pose::new(DMat3::IDENTITY, DVec3::new(0.0, 0.0, 500.0));
    let rgb = RgbImage::new(64, 64);
    let gt_only = draw_overlay(
        &rgb,
        &K,
        &[OverlayItem {
            model: &model,
            pose,
            style: PoseStyle::GroundTruth,
        }],
        &OverlayOptions::default(),
    );
    let c = object_colour(1).0;
    let light = Rgb(c.map(|v| ((v as u16 + 255) / 2) as u8));
    let (u, v) = pixel(DVec3::new(-10.0, -10.0, 490.0));
    assert_eq!(*gt_only.get_pixel(u, v), light);
    assert!(!gt_only.pixels().any(|p| p.0 == c));
    // With the estimate at the same pose listed first, the estimate still ends on top.
    let est = OverlayItem {
        model: &model,
        pose,
        style: PoseStyle::Estimate,
    };
    let gt = OverlayItem {
        style: PoseStyle::GroundTruth,
        ..est
    };
    let both = draw_overlay(&rgb, &K, &[est, gt], &OverlayOptions::default());
    assert_eq!(both.get_pixel(u, v).0, c);
}

#[test]
fn clipping_at_the_near_plane_and_the_border() {
    // Liang-Barsky against [0, 10] x [0, 10].
    let max = DVec2::new(10.0, 10.0);
    let (a, b) = clip_to_rect(DVec2::new(-10.0, 5.0), DVec2::new(20.0, 5.0), max).unwrap();
    assert_eq!((a, b), (DVec2::new(0.0, 5.0), DVec2::new(10.0, 5.0)));
    let (a, b) = clip_to_rect(DVec2::new(-5.0, 0.0), DVec2::new(5.0, 10.0), max).unwrap();
    assert!(
        (a - DVec2::new(0.0, 5.0)).length() < 1e-12 && (b - DVec2::new(5.0, 10.0)).length() < 1e-12
    );
    assert!(clip_to_rect(DVec2::new(-5.0, 8.0), DVec2::new(8.0, 21.0), max).is_none());
    assert!(clip_to_rect(DVec2::new(11.0, 0.0), DVec2::new(11.0, 10.0), max).is_none());
    // Near plane z = 1: the part behind is cut off.
    let (a, b) =
        clip_to_near_plane(DVec3::new(0.0, 0.0, -9.0), DVec3::new(10.0, 0.0, 11.0), 1.0).unwrap();
    assert_eq!(
        (a, b),
        (DVec3::new(5.0, 0.0, 1.0), DVec3::new(10.0, 0.0, 11.0))
    );
    assert!(clip_to_near_plane(DVec3::new(0.0, 0.0, -1.0), DVec3::ZERO, 1.0).is_none());

    // A long box straddling the camera (z from -300 to 99 700 mm in the camera frame): its
    // front face is behind the camera and not drawn; its far face projects to a small square
    // around the centre (u, v = 31.5 +- 2.0); the four long edges, cut at the near plane,
    // run from outside the image to that square along the image diagonals.
    let mut model = cube(2);
    model.info.min_mm = [-400.0, -400.0, -400.0];
    model.info.size_mm = [800.0, 800.0, 100_000.0];
    let pose = Pose::new(DMat3::IDENTITY, DVec3::new(0.0, 0.0, 100.0));
    let rgb = RgbImage::new(64, 64);
    let item = OverlayItem {
        model: &model,
        pose,
        style: PoseStyle::Estimate,
    };
    let opts = OverlayOptions {
        points_per_object: 0,
        ..Default::default()
    };
    let out = draw_overlay(&rgb, &K, &[item], &opts);
    let colour = object_colour(2);
    for (u, v) in [(0, 0), (63, 63), (0, 63), (63, 0), (29, 29), (34, 34)] {
        assert_eq!(*out.get_pixel(u, v), colour, "{u},{v}");
    }
    for (u, v) in [(31, 31), (31, 5), (5, 31), (58, 31)] {
        assert_eq!(*out.get_pixel(u, v), Rgb([0, 0, 0]), "{u},{v}");
    }
}
