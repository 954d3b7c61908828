//! A known scene (a box resting on a plane, seen from an oblique camera) renders exact depth
//! and masks: every pixel centre is checked against an independent f64 ray-box/ray-plane
//! computation.

use glam::{Affine3A, DMat3, DVec3, Vec3};
use pam_render::accel::{Blas, Instance, SceneAccel};
use pam_render::camera::{Camera, pose_to_affine};
use pam_render::gbuffer::{GBuffer, NO_INSTANCE};
use scenes::{Intrinsics, Pose};

mod common;
use common::{box_mesh, look_at, plane_mesh};

/// Ray-box slab test in f64: the entry parameter, if any.
fn ray_box(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (ta, tb) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
        t0 = t0.max(ta.min(tb));
        t1 = t1.min(ta.max(tb));
    }
    (t0 <= t1).then_some(t0)
}

#[test]
fn box_on_plane_depth_is_exact_at_pixel_centres() {
    let half = Vec3::new(40.0, 25.0, 30.0);
    let meshes = [box_mesh(half), plane_mesh(400.0)];
    let blases: Vec<Blas> = meshes.iter().map(Blas::build).collect();
    // The box rests on the plane, yawed by 30 degrees, off the origin.
    let yaw = 30f64.to_radians();
    let box_pose = Pose::new(
        DMat3::from_rotation_z(yaw),
        DVec3::new(20.0, -10.0, half.z as f64),
    );
    let instances = vec![
        Instance {
            blas: 0,
            model_to_world: pose_to_affine(&box_pose),
        },
        Instance {
            blas: 1,
            model_to_world: Affine3A::IDENTITY,
        },
    ];
    let accel = SceneAccel::build(blases.iter().collect(), instances);
    let k = Intrinsics {
        fx: 580.0,
        fy: 575.0,
        cx: 160.3,
        cy: 119.7,
        width: 320,
        height: 240,
    };
    let camera = Camera::new(
        k,
        look_at(
            DVec3::new(350.0, -420.0, 520.0),
            DVec3::new(10.0, 0.0, 20.0),
        ),
    );
    let g = GBuffer::trace(&accel, &camera);

    let c2w = camera.world_to_camera.inverse();
    let b2w_inv = box_pose.inverse();
    // The independent answer for a continuous pixel position: (z-depth, instance).
    let expected = |u: f64, v: f64| {
        let (o, d) = (c2w.t_mm, c2w.r * k.ray_direction(u, v));
        let (ob, db) = (b2w_inv.transform_point(o), b2w_inv.transform_vector(d));
        let hb = ray_box(ob, db, -half.as_dvec3(), half.as_dvec3());
        let tp = -o.z / d.z;
        let p = o + d * tp;
        let hp = (tp > 0.0 && p.x.abs() <= 400.0 && p.y.abs() <= 400.0).then_some(tp);
        match (hb, hp) {
            (Some(a), Some(b)) if a <= b => (a, 0),
            (Some(a), None) => (a, 0),
            (_, Some(b)) => (b, 1),
            (None, None) => (0.0, NO_INSTANCE),
        }
    };
    let (mut box_px, mut edge_px, mut worst) = (0usize, 0usize, 0.0f64);
    for v in 0..k.height {
        for u in 0..k.width {
            let i = g.index(u, v);
            let (expect_t, expect_inst) = expected(u as f64, v as f64);
            if g.instance[i] != expect_inst {
                // Only a centre ray within a hundredth of a pixel of a silhouette may differ.
                let e = 0.01;
                let on_edge = [(e, 0.0), (-e, 0.0), (0.0, e), (0.0, -e)]
                    .iter()
                    .any(|&(du, dv)| expected(u as f64 + du, v as f64 + dv).1 == g.instance[i]);
                assert!(
                    on_edge,
                    "pixel ({u},{v}): instance {} expected {expect_inst}",
                    g.instance[i]
                );
                edge_px += 1;
                continue;
            }
            if expect_inst == 0 {
                box_px += 1;
            }
            // The ray parameter is z-depth because the camera-frame direction has z = 1.
            let err = (g.depth_mm[i] as f64 - expect_t).abs();
            worst = worst.max(err);
            assert!(
                err < 0.01,
                "pixel ({u},{v}): depth {} expected {expect_t}",
                g.depth_mm[i]
            );
        }
    }
    assert!(edge_px < 5, "{edge_px} pixels disagree on the silhouette");
    assert!(box_px > 2000, "the box covers {box_px} pixels");
    assert!(worst < 0.01, "worst depth error {worst} mm");
}
