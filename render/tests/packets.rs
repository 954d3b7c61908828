//! Ray packets agree with single rays: the same closest `t` and triangle (up to equal-`t`
//! ties on shared edges) and the same any-hit answer, lane by lane; the packet-traced
//! G-buffer equals a per-pixel trace of the scene, and shadow packets a ray-by-ray test. The
//! path tracer's one-level world tree finds what the two-level accelerator finds.

use glam::{Affine3A, DMat3, DVec3, Vec3A};
use obvhs::ray::Ray;
use pam_render::accel::{Blas, Instance, LANES, RayPacket, SceneAccel, WorldBvh};
use pam_render::camera::{Camera, pose_to_affine};
use pam_render::gbuffer::{GBuffer, NO_INSTANCE};
use rand::RngExt;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng as StdRng;
use scenes::procedural::builtin_shape;
use scenes::{Intrinsics, Pose};

mod common;
use common::{look_at, plane_mesh};

/// Rays from around the mesh towards points near it: some hit, some graze, some miss.
fn random_rays(rng: &mut StdRng, n: usize) -> Vec<Ray> {
    (0..n)
        .map(|_| {
            let o = Vec3A::new(
                rng.random_range(-300.0..300.0),
                rng.random_range(-300.0..300.0),
                rng.random_range(150.0..400.0),
            );
            let target = Vec3A::new(
                rng.random_range(-90.0..90.0),
                rng.random_range(-90.0..90.0),
                rng.random_range(-90.0..90.0),
            );
            let tmax = if rng.random_bool(0.2) {
                rng.random_range(100.0..500.0)
            } else {
                f32::INFINITY
            };
            Ray::new(o, (target - o).normalize(), 0.0, tmax)
        })
        .collect()
}

#[test]
fn packets_find_what_single_rays_find() {
    let mesh = builtin_shape("drill").expect("the drill is built in").mesh;
    let blas = Blas::build(&mesh);
    let mut rng = StdRng::seed_from_u64(7);
    let rays = random_rays(&mut rng, 4000);
    let (mut hits, mut ties) = (0, 0);
    for chunk in rays.chunks(LANES - 1) {
        // One lane short: the last lane stays inactive and must report nothing.
        let packet = RayPacket::new(chunk);
        let closest = blas.closest_packet(&packet);
        let occluded = blas.occluded_packet(&packet);
        for (i, ray) in chunk.iter().enumerate() {
            let single = blas.closest(ray);
            assert_eq!(occluded[i], blas.occluded(ray), "lane {i} any-hit");
            match (single, closest[i]) {
                (None, None) => {}
                (Some(a), Some(b)) => {
                    hits += 1;
                    assert_eq!(
                        a.t.to_bits(),
                        b.t.to_bits(),
                        "lane {i}: t {} vs {}",
                        a.t,
                        b.t
                    );
                    if a.triangle != b.triangle {
                        ties += 1;
                    } else {
                        assert_eq!(a.uv, b.uv);
                    }
                }
                (a, b) => panic!("lane {i}: single ray {a:?}, packet {b:?}"),
            }
        }
        assert_eq!(closest[chunk.len()..].iter().flatten().count(), 0);
        assert!(!occluded[chunk.len()..].iter().any(|&o| o));
    }
    assert!(hits > 1000, "only {hits} rays hit the drill");
    // Equal t on a different triangle happens only on shared edges: rare.
    assert!(ties * 100 < hits, "{ties} ties in {hits} hits");
}

/// Four objects on a plane, two of them the same mesh, their boxes overlapping.
fn clutter() -> (Vec<Blas>, Vec<Instance>) {
    let meshes = [
        builtin_shape("mug").expect("built in").mesh,
        builtin_shape("clamp").expect("built in").mesh,
        builtin_shape("banana").expect("built in").mesh,
        plane_mesh(600.0),
    ];
    let blases: Vec<Blas> = meshes.iter().map(Blas::build).collect();
    let place = |blas: usize, yaw: f64, t: [f64; 3]| Instance {
        blas,
        model_to_world: pose_to_affine(&Pose::new(DMat3::from_rotation_z(yaw), DVec3::from(t))),
    };
    let instances = vec![
        place(0, 0.3, [0.0, 0.0, 50.0]),
        place(1, 1.2, [40.0, 30.0, 30.0]),
        place(2, -0.7, [-50.0, 20.0, 20.0]),
        place(1, 2.5, [10.0, -60.0, 25.0]),
        Instance {
            blas: 3,
            model_to_world: Affine3A::IDENTITY,
        },
    ];
    (blases, instances)
}

#[test]
fn the_world_bvh_finds_what_the_two_level_accelerator_finds() {
    let (blases, instances) = clutter();
    let accel = SceneAccel::build(blases.iter().collect(), instances);
    let world = WorldBvh::build(&accel);
    let total: usize = (0..accel.instances().len())
        .map(|i| accel.blas_of(i).triangle_count())
        .sum();
    assert_eq!(world.triangle_count(), total);
    assert_eq!(world.instance_count(), 5);
    // Rays from inside the pile and from above it, in every direction, some of them short.
    let mut rng = StdRng::seed_from_u64(11);
    let n = 20_000;
    let (mut hits, mut blocked, mut differ) = (0, 0, 0);
    for _ in 0..n {
        let o = Vec3A::new(
            rng.random_range(-120.0..120.0),
            rng.random_range(-120.0..120.0),
            rng.random_range(1.0..200.0),
        );
        let d = Vec3A::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize_or_zero();
        if d == Vec3A::ZERO {
            continue;
        }
        let tmax = if rng.random_bool(0.3) {
            rng.random_range(5.0..150.0)
        } else {
            f32::INFINITY
        };
        let ray = Ray::new(o, d, 0.0, tmax);
        match (accel.closest(&ray), world.closest(&ray)) {
            (None, None) => {}
            (Some(a), Some(b)) => {
                hits += 1;
                // The world's triangles are the models' placed once, in f32: the same hit up
                // to rounding, and on the same triangle unless two are that close.
                assert!(
                    (a.t - b.t).abs() <= 1e-3 * (1.0 + a.t),
                    "t {} vs {}",
                    a.t,
                    b.t
                );
                if (a.instance, a.triangle) == (b.instance, b.triangle) {
                    assert!((a.uv - b.uv).abs().max_element() < 1e-3, "{a:?} vs {b:?}");
                } else {
                    differ += 1;
                }
            }
            // A ray that grazes an edge may go either way.
            (a, b) => {
                differ += 1;
                assert!(differ < 20, "ray {ray:?}: two-level {a:?}, world {b:?}");
            }
        }
        let occluded = accel.occluded(&ray);
        blocked += occluded as usize;
        differ += (occluded != world.occluded(&ray)) as usize;
    }
    assert!(
        hits > n / 3 && blocked == hits,
        "{hits} hits, {blocked} blocked of {n}"
    );
    assert!(differ * 500 < n, "{differ} of {n} rays disagree");
}

#[test]
fn a_packet_traced_gbuffer_equals_a_per_pixel_trace() {
    let (blases, instances) = clutter();
    let accel = SceneAccel::build(blases.iter().collect(), instances);
    // 203 x 97: neither side a multiple of the 4x2 packet or the 16-pixel tile.
    let k = Intrinsics {
        fx: 300.0,
        fy: 300.0,
        cx: 101.2,
        cy: 48.7,
        width: 203,
        height: 97,
    };
    let camera = Camera::new(
        k,
        look_at(DVec3::new(260.0, -330.0, 380.0), DVec3::new(0.0, 0.0, 30.0)),
    );
    let g = GBuffer::trace(&accel, &camera);
    let c2w = camera.camera_to_world();
    let (mut objects, mut ties) = (0, 0);
    for v in 0..k.height {
        for u in 0..k.width {
            let single = accel.closest(&camera.ray(&c2w, u as f64, v as f64));
            let i = g.index(u, v);
            let packet = g.hits[i];
            assert_eq!(
                single.map(|h| (h.t.to_bits(), h.instance)),
                packet.map(|h| (h.t.to_bits(), h.instance)),
                "pixel ({u}, {v})"
            );
            if let (Some(a), Some(b)) = (single, packet) {
                ties += (a.triangle != b.triangle) as usize;
            }
            objects += (g.instance[i] != NO_INSTANCE && g.instance[i] < 4) as usize;
        }
    }
    assert!(objects > 2000, "only {objects} object pixels");

    // Shadow segments from every hit point to a light, in packets of neighbouring pixels.
    let light = Vec3A::new(-150.0, 120.0, 420.0);
    let segments: Vec<Ray> = g
        .hits
        .iter()
        .enumerate()
        .filter_map(|(i, h)| {
            let h = (*h)?;
            let (u, v) = (i as u32 % k.width, i as u32 / k.width);
            let ray = camera.ray(&c2w, u as f64, v as f64);
            let p = ray.origin + ray.direction * (h.t - 0.05);
            Some(Ray::new(p, light - p, 0.0, 1.0))
        })
        .collect();
    let mut shadowed = 0;
    for chunk in segments.chunks(LANES) {
        let packet = accel.occluded_packet(&RayPacket::new(chunk));
        for (i, r) in chunk.iter().enumerate() {
            assert_eq!(packet[i], accel.occluded(r), "segment {r:?}");
            shadowed += packet[i] as usize;
        }
    }
    assert!(
        shadowed > 200 && shadowed < segments.len() - 200,
        "{shadowed} of {} shadowed",
        segments.len()
    );
    assert!(ties * 100 < objects, "{ties} ties");
}
