//! Rigid alignment: exact recovery of known transforms, and the YCB mesh <-> points.xyz
//! offsets on the shared data, checked against the real frames' pixels.

use glam::DVec3;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::catalogue::CatalogueOptions;
use scenes::real::mesh_offset::offsets_only;
use scenes::real::{AlignOptions, PoseFrame, YcbVideo, align, ycbv_mesh_offsets};
use scenes::{Catalogue, LoadOptions, Pose, Quaternion};

use super::support::fraction_in_mask;
use super::ycbv::fit;
use crate::common;

/// A lumpy, asymmetric cloud (mm): a 120 x 40 x 20 bar with a 20 x 60 x 20 arm near one end
/// and a small knob, so no rotation maps it onto itself.
fn asymmetric_cloud(rng: &mut ChaCha8Rng, n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let r = |rng: &mut ChaCha8Rng, a: f64, b: f64| rng.random_range(a..b);
            match i % 5 {
                0..=2 => DVec3::new(
                    r(rng, -60.0, 60.0),
                    r(rng, -20.0, 20.0),
                    r(rng, -10.0, 10.0),
                ),
                3 => DVec3::new(r(rng, 30.0, 50.0), r(rng, 20.0, 80.0), r(rng, -10.0, 10.0)),
                _ => DVec3::new(r(rng, -55.0, -45.0), r(rng, -5.0, 5.0), r(rng, 10.0, 25.0)),
            }
        })
        .collect()
}

fn random_pose(rng: &mut ChaCha8Rng) -> Pose {
    let axis = DVec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    );
    let angle = rng.random_range(0.0..std::f64::consts::PI);
    let t = DVec3::new(
        rng.random_range(-300.0..300.0),
        rng.random_range(-300.0..300.0),
        rng.random_range(-300.0..300.0),
    );
    Pose::from_quaternion(Quaternion::from_axis_angle(axis, angle), t)
}

#[test]
fn recovers_random_rigid_transforms_exactly() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for case in 0..6 {
        let target = asymmetric_cloud(&mut rng, 1500);
        let truth = random_pose(&mut rng);
        // source = truth⁻¹ · target, shuffled: the alignment must find `truth`.
        let inv = truth.inverse();
        let mut source: Vec<DVec3> = target.iter().map(|&p| inv.transform_point(p)).collect();
        source.shuffle(&mut rng);
        if case % 2 == 1 {
            // A partial view: a third of the points.
            source.truncate(500);
        }
        let a = align(&source, &target, &AlignOptions::default()).unwrap();
        // Matrix entries, not the quaternion angle: 2 acos(q·q') cannot resolve angles
        // below ~1e-8 rad in f64.
        let r_err = (a.transform.r - truth.r)
            .to_cols_array()
            .iter()
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let dist = (a.transform.t_mm - truth.t_mm).length();
        println!(
            "case {case}: max |ΔR| {r_err:.2e}, {dist:.2e} mm, rms {:.2e} mm, start {}",
            a.rms_mm, a.start
        );
        assert!(
            r_err < 1e-12 && dist < 1e-9,
            "case {case}: {r_err}, {dist} mm"
        );
        assert!(a.rms_mm < 1e-9, "case {case}: {}", a.rms_mm);
    }
}

#[test]
fn noisy_copies_align_to_within_the_noise() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let target = asymmetric_cloud(&mut rng, 3000);
    let truth = random_pose(&mut rng);
    let inv = truth.inverse();
    // Uniform noise of +-0.5 mm per axis: RMS displacement 0.5 mm (sqrt(3 * 0.5² / 3)).
    let source: Vec<DVec3> = target
        .iter()
        .map(|&p| {
            let n = DVec3::new(
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
            );
            inv.transform_point(p) + n
        })
        .collect();
    let a = align(&source, &target, &AlignOptions::default()).unwrap();
    let (angle, dist) = a.transform.distance_to(&truth);
    println!(
        "noisy: {:.4} deg, {dist:.4} mm, rms {:.3} mm",
        angle.to_degrees(),
        a.rms_mm
    );
    assert!(
        angle.to_degrees() < 0.05 && dist < 0.1,
        "{angle} rad, {dist} mm"
    );
    // Nearest points, not the true partners: at most the noise's RMS.
    assert!(a.rms_mm < 0.5 + 1e-6, "{}", a.rms_mm);
}

#[test]
fn ycb_meshes_align_with_points_xyz_and_cover_the_masks_as_well() {
    let (Some(root), Some(meshes)) = (super::ycbv::root(), common::shared("meshes/ycbv")) else {
        return;
    };
    let ds = YcbVideo::open(&root).unwrap();
    let options = CatalogueOptions {
        mesh: LoadOptions {
            skip_textures: true,
            ..Default::default()
        },
        ..Default::default()
    };
    let catalogue = Catalogue::load(&meshes, &options).unwrap();
    let started = std::time::Instant::now();
    let offsets = ycbv_mesh_offsets(&ds, &catalogue).unwrap();
    println!(
        "{} offsets in {:.1} s\nclass name                   rms mm  rotation deg  translation mm (mesh -> points)",
        offsets.len(),
        started.elapsed().as_secs_f64()
    );
    assert_eq!(offsets.len(), 21);
    for (&cls, o) in &offsets {
        let (angle, _) = o.mesh_to_points.distance_to(&Pose::IDENTITY);
        let t = o.mesh_to_points.t_mm;
        println!(
            "{cls:5} {:22} {:6.3} {:12.4}  ({:8.3}, {:8.3}, {:8.3})",
            ds.class_name(cls).unwrap(),
            o.rms_mm,
            angle.to_degrees(),
            t.x,
            t.y,
            t.z
        );
    }
    for (&cls, o) in &offsets {
        // points.xyz is written to 1 µm, and YCB-Video's models are these scans moved; the
        // bound leaves room for the 100k-sample surface spacing (~0.5 mm) and the scans'
        // re-meshing, and is far below a wrong fit (a box turned by a few degrees is mm off).
        assert!(o.rms_mm < 1.0, "class {cls}: rms {} mm", o.rms_mm);
    }

    // The aligned mesh on the real frames, against points.xyz with the pose as read.
    let pose_frame = PoseFrame::Mesh(offsets_only(&offsets));
    let in_mesh_frame = YcbVideo::open(&root).unwrap().with_pose_frame(pose_frame);
    for id in ["data/0000/000001", "data/0000/000002", "data_syn/000000"] {
        let f = ds.frame(id).unwrap();
        let g = in_mesh_frame.frame(id).unwrap();
        for (i, (o, om)) in f.objects.iter().zip(&g.objects).enumerate() {
            let model = catalogue.get(o.obj_id).unwrap();
            let verts: Vec<DVec3> = model.mesh.positions.iter().map(|p| p.as_dvec3()).collect();
            let pts = ds.points_xyz_of(o.obj_id).unwrap();
            // pose_mesh = pose_points ∘ offset, written out: R_p (R_o m + t_o) + t_p.
            let off = offsets[&o.obj_id].mesh_to_points;
            let m = verts[17];
            let by_hand = o.pose.r * (off.r * m + off.t_mm) + o.pose.t_mm;
            assert!((om.pose.transform_point(m) - by_hand).length() < 1e-9);
            let with_points = fit(&f, i, &pts, &o.pose);
            let with_mesh = fit(&g, i, &verts, &om.pose);
            let unaligned = fraction_in_mask(&verts, &o.pose, &f.intrinsics, &o.mask_visib);
            println!(
                "{id} cls {:2}: own mask points {:.3} / mesh {:.3} (unaligned {:.3}); any mask \
                 points {:.3} / mesh {:.3}; |depth| median points {:.2} / mesh {:.2} mm",
                o.obj_id,
                with_points.in_own_mask,
                with_mesh.in_own_mask,
                unaligned,
                with_points.in_any_mask,
                with_mesh.in_any_mask,
                with_points.depth_median_abs_mm,
                with_mesh.depth_median_abs_mm
            );
            // Where another object hides part of this one (the mug, data_syn's gelatin box),
            // the two point sets sample the hidden part differently, so the own-mask
            // fractions are compared on the unoccluded objects; all are compared on the union.
            if with_points.in_own_mask > 0.9 {
                assert!(with_mesh.in_own_mask > with_points.in_own_mask - 0.03);
            }
            assert!(with_mesh.in_any_mask > with_points.in_any_mask - 0.03);
            // Where the object is mostly visible (data_syn's tomato can shows 45 pixels): the
            // mesh predicts the depth as well, and the offset matters (without it the mesh
            // lands tens of mm off).
            if with_points.in_own_mask > 0.5 {
                assert!(with_mesh.depth_median_abs_mm < with_points.depth_median_abs_mm + 1.0);
                assert!(
                    unaligned < with_mesh.in_own_mask - 0.15,
                    "{id} cls {}",
                    o.obj_id
                );
            }
        }
    }

    // A class without an offset is an error, not a pose left in the points frame.
    let mut partial = offsets_only(&offsets);
    partial.remove(&14);
    let err = YcbVideo::open(&root)
        .unwrap()
        .with_pose_frame(PoseFrame::Mesh(partial))
        .frame("data/0000/000001")
        .unwrap_err()
        .to_string();
    assert!(err.contains("025_mug") && err.contains("offset"), "{err}");
}
