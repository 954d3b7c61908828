//! `physics` placement: objects dropped from random poses above the placement area settle
//! under gravity with rapier (BlenderProc's `simulate_physics_and_fix_final_poses`).
//!
//! Units are mm and s; rapier is told so through `length_unit` (its tolerances are scaled for
//! objects of about 100 mm). Colliders are each model's convex hull (shared, computed once per
//! run); the ground is a slab whose top is z = 0 (a table top, a floor, or 10 m for no visible
//! support), with walls at the support's edges when the scene has walls or a floor. One fixed
//! time step of [`DT_S`]; the preset's Bullet-style settings map onto rapier's as
//! [`integration`] says. Rapier runs on the calling thread (its `parallel` feature is off) and
//! its hash maps use a fixed hasher, so a scene settles the same way on every run of the same
//! binary.
//!
//! An object counts as resting once it moved less than [`REST_SHIFT_MM`] and
//! [`REST_TURN_RAD`] over the last [`REST_WINDOW_S`]: stiff contacts keep bodies of a pile
//! jittering at a few mm/s without going anywhere, so velocities say little. The simulation
//! stops early once all rest; at the end, objects that left the support or still move by more
//! than [`RUNAWAY_SHIFT_MM`] or [`RUNAWAY_TURN_RAD`] per window are re-dropped from above the
//! pile, and so is the upper of two that overlap by more than [`MAX_PENETRATION_MM`]; then all
//! settle again for [`RESETTLE_S`], up to [`RESETTLE_ROUNDS`] times, after which what is still
//! wrong is left out (so a scene can hold fewer objects than drawn, rarely).
//! Each round ends with [`relax`], which lets the contacts push out the mm or so of
//! penetration a pile's weight leaves.

use glam::{DMat3, Vec3};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use scenes::Pose;
use scenes::preset::{Physics, SceneSetup, Support};

use super::hulls::{ModelHull, from_parry, overlap, penetration, to_parry, z_extent};
use super::stable::{inside_support, pose_at, uniform_sym};
use super::{random_rotation, uniform, world_com};

/// The fixed simulation step, s.
pub const DT_S: f64 = 1.0 / 60.0;
/// Gravity, mm/s².
pub const GRAVITY_MM_S2: f64 = 9810.0;
/// An object that moved less than this in the last [`REST_WINDOW_S`] counts as resting.
pub const REST_SHIFT_MM: f32 = 1.0;
pub const REST_TURN_RAD: f32 = 0.01;
pub const REST_WINDOW_S: f64 = 0.5;
/// An object that moved more than this in the last window at the end is removed; slower creep
/// is accepted (the frame is a snapshot, and the pose is contact-free all the same).
pub const RUNAWAY_SHIFT_MM: f32 = 10.0;
pub const RUNAWAY_TURN_RAD: f32 = 0.1;
/// Simulated time after removing objects, s, and how often that may happen.
pub const RESETTLE_S: f64 = 1.0;
pub const RESETTLE_ROUNDS: usize = 2;
/// Contact stiffness between objects, Hz (rapier's default of 30 Hz lets piles sink into each
/// other by several mm); contacts with the ground and walls get twice this.
pub const CONTACT_HZ: f32 = 200.0;
/// Deeper overlaps after settling remove the upper object of the pair, mm.
pub const MAX_PENETRATION_MM: f64 = 0.5;
/// Steps of [`relax`] after settling.
pub const RELAX_STEPS: usize = 15;
/// Density of every object, kg/mm³ (water): masses come out in kg.
const DENSITY: f32 = 1e-6;
/// Height of the invisible walls around a floor, mm.
const BARRIER_HEIGHT_MM: f32 = 1000.0;

/// Rapier's integration parameters for the preset: BlenderProc's `substeps` per 1/24 s frame
/// become as many solver substeps per [`DT_S`] step (at least 1), and its
/// `solver_iterations` per substep become PGS iterations at one tenth of the count (1-4), since
/// rapier's substepping solver converges with far fewer.
pub fn integration(p: &Physics) -> IntegrationParameters {
    let mut ip = IntegrationParameters {
        dt: DT_S as f32,
        // Rapier's tolerances are tuned for 1-unit objects; ours are about 100 mm.
        length_unit: 100.0,
        ..IntegrationParameters::default()
    };
    ip.num_solver_iterations = ((p.substeps as f64 * 24.0 * DT_S).ceil() as usize).clamp(1, 32);
    ip.num_internal_pgs_iterations = (p.solver_iterations as usize / 10).clamp(1, 4);
    ip.contact_softness.natural_frequency = CONTACT_HZ;
    ip.static_contact_softness.natural_frequency = 2.0 * CONTACT_HZ;
    ip
}

/// Bullet/Blender damping `d` (the fraction of velocity lost per second) as rapier's damping
/// coefficient `c` (v' = v / (1 + c dt) per step, about e^{-c t}).
pub fn damping_coefficient(d: f64) -> f32 {
    (-(1.0 - d.clamp(0.0, 0.999)).ln()) as f32
}

/// Drops `models` (library indices) and lets them settle. Returns the survivors as (model,
/// model-to-world pose), in the order of `models`.
pub fn drop_and_settle(
    scene: &SceneSetup,
    hulls: &[ModelHull],
    models: &[usize],
    rng: &mut ChaCha8Rng,
) -> Vec<(usize, Pose)> {
    let starts = start_poses(scene, hulls, models, rng);
    let p = &scene.physics;
    let [sx, sy] = scene.support_size_mm.map(|s| (s.abs() / 2.0) as f32);
    let mut world = PhysicsWorld {
        gravity: Vector::new(0.0, 0.0, -GRAVITY_MM_S2 as f32),
        integration_parameters: integration(p),
        ..PhysicsWorld::default()
    };
    let friction = p.friction.max(0.0) as f32;
    add_statics(&mut world, scene, friction);
    let damping = damping_coefficient(p.damping);
    let handles: Vec<RigidBodyHandle> = starts
        .iter()
        .map(|(m, pose)| {
            let body = RigidBodyBuilder::dynamic()
                .pose(to_parry(pose))
                .linear_damping(damping)
                .angular_damping(damping)
                .ccd_enabled(true);
            let collider = ColliderBuilder::new(hulls[*m].shape.clone())
                .density(DENSITY)
                .friction(friction)
                .restitution(0.0);
            world.insert(body, collider).0
        })
        .collect();

    let t = p.settle_time_s;
    let (t_min, t_max) = (t.min.min(t.max).max(0.0), t.max.max(t.min).max(0.0));
    let mut alive = vec![true; handles.len()];
    let mut moving = settle(&mut world, &handles, &alive, t_min, t_max);
    let on_support = |world: &PhysicsWorld, k: usize| {
        let pose = from_parry(world.bodies[handles[k]].position());
        let hull = &hulls[starts[k].0];
        let c = world_com(&pose, hull);
        match scene.support {
            Support::None => c.z > 0.0,
            _ => c.x.abs() <= sx as f64 && c.y.abs() <= sy as f64 && z_extent(hull, &pose).0 > -5.0,
        }
    };
    let pose_of = |world: &PhysicsWorld, k: usize| from_parry(world.bodies[handles[k]].position());
    for round in 0..=RESETTLE_ROUNDS {
        relax(&mut world, &handles, &alive);
        let mut gone: Vec<bool> = (0..handles.len())
            .map(|k| alive[k] && (moving[k] || !on_support(&world, k)))
            .collect();
        // Of a pair rapier's contacts let overlap (it happens between some many-faced hulls),
        // the upper object goes.
        let live: Vec<usize> = (0..handles.len()).filter(|&k| alive[k]).collect();
        for (i, &a) in live.iter().enumerate() {
            for &b in &live[i + 1..] {
                let (pa, pb) = (pose_of(&world, a), pose_of(&world, b));
                let (ha, hb) = (&hulls[starts[a].0], &hulls[starts[b].0]);
                if penetration(ha, &pa, hb, &pb) > MAX_PENETRATION_MM {
                    let upper = if world_com(&pa, ha).z >= world_com(&pb, hb).z {
                        a
                    } else {
                        b
                    };
                    gone[upper] = true;
                }
            }
        }
        if !gone.iter().any(|&g| g) {
            break;
        }
        if round == RESETTLE_ROUNDS {
            // Out of rounds: what is still wrong is left out.
            for k in 0..handles.len() {
                alive[k] &= !gone[k];
            }
            break;
        }
        // Re-drop them from above the pile, in index order.
        let top = (0..handles.len())
            .filter(|&k| alive[k] && !gone[k])
            .map(|k| z_extent(&hulls[starts[k].0], &pose_of(&world, k)).1)
            .fold(0.0, f64::max);
        let [ax, ay] = scene.placement_area_mm.map(|a| a.abs() / 2.0);
        for k in (0..handles.len()).filter(|&k| gone[k]) {
            let hull = &hulls[starts[k].0];
            let r = start_rotation(scene, rng);
            let pose = pose_at(
                hull,
                r,
                uniform_sym(rng, ax),
                uniform_sym(rng, ay),
                top + 20.0,
            );
            let b = &mut world.bodies[handles[k]];
            b.set_position(to_parry(&pose), true);
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
        world.gravity = Vector::new(0.0, 0.0, -GRAVITY_MM_S2 as f32);
        world.wake_up_all(true);
        moving = settle(&mut world, &handles, &alive, RESETTLE_S, RESETTLE_S);
    }
    (0..handles.len())
        .filter(|&k| alive[k])
        .map(|k| (starts[k].0, from_parry(world.bodies[handles[k]].position())))
        .collect()
}

/// The ground slab and the walls, as colliders of one fixed body.
fn add_statics(world: &mut PhysicsWorld, scene: &SceneSetup, friction: f32) {
    let [sx, sy] = scene.support_size_mm.map(|s| (s.abs() / 2.0) as f32);
    let ground = world.insert_body(RigidBodyBuilder::fixed());
    let mut boxes: Vec<(Vec3, Vec3)> = Vec::new();
    // A slab, not a half-space: parry 0.31's half-space contacts let some convex polyhedra
    // (the banana, the bowl) sink through it.
    let (gx, gy) = match scene.support {
        Support::Table => (sx, sy),
        Support::Floor => (sx + 100.0, sy + 100.0),
        Support::None => (sx.max(5000.0), sy.max(5000.0)),
    };
    let t = 50.0;
    boxes.push((Vec3::new(gx, gy, t), Vec3::new(0.0, 0.0, -t)));
    if scene.walls || scene.support == Support::Floor {
        let h = if scene.walls {
            scene.wall_height_mm.abs() as f32
        } else {
            BARRIER_HEIGHT_MM
        };
        let (x, y) = (
            Vec3::new(t, sy + 2.0 * t, h / 2.0),
            Vec3::new(sx + 2.0 * t, t, h / 2.0),
        );
        boxes.push((x, Vec3::new(sx + t, 0.0, h / 2.0)));
        boxes.push((x, Vec3::new(-sx - t, 0.0, h / 2.0)));
        boxes.push((y, Vec3::new(0.0, sy + t, h / 2.0)));
        boxes.push((y, Vec3::new(0.0, -sy - t, h / 2.0)));
    }
    for (half, at) in boxes {
        let c = ColliderBuilder::new(SharedShape::cuboid(half.x, half.y, half.z))
            .translation(Vector::from_array(at.to_array()))
            .friction(friction);
        world.insert_collider(c, Some(ground));
    }
}

/// Lets the contacts push out what penetration the load left (a mm or two under a pile):
/// without gravity, and at rest before every step, bodies move only by the solver's
/// correction, which ends where they touch.
fn relax(world: &mut PhysicsWorld, handles: &[RigidBodyHandle], alive: &[bool]) {
    world.gravity = Vector::ZERO;
    for _ in 0..RELAX_STEPS {
        for (h, _) in handles.iter().zip(alive).filter(|(_, a)| **a) {
            let b = &mut world.bodies[*h];
            b.set_linvel(Vector::ZERO, true);
            b.set_angvel(Vector::ZERO, true);
        }
        world.step();
    }
}

/// Steps the world for at least `t_min` and at most `t_max` seconds, until every live body
/// rests; returns which bodies still move by more than the runaway limits.
fn settle(
    world: &mut PhysicsWorld,
    handles: &[RigidBodyHandle],
    alive: &[bool],
    t_min: f64,
    t_max: f64,
) -> Vec<bool> {
    let window = (REST_WINDOW_S / DT_S).round().max(1.0) as usize;
    let (min_steps, max_steps) = (
        (t_min / DT_S).ceil() as usize,
        (t_max / DT_S).ceil() as usize,
    );
    let poses = |world: &PhysicsWorld| -> Vec<rapier3d::math::Pose> {
        (0..handles.len())
            .map(|k| match alive[k] {
                true => *world.bodies[handles[k]].position(),
                false => rapier3d::math::Pose::IDENTITY,
            })
            .collect()
    };
    let mut previous = poses(world);
    let mut moving = alive.to_vec();
    let mut runaway = vec![false; alive.len()];
    for step in 1..=max_steps.max(1) {
        world.step();
        if step % window == 0 || step == max_steps {
            let now = poses(world);
            for (k, (a, b)) in previous.iter().zip(&now).enumerate() {
                let shift = (a.translation - b.translation).length();
                let turn = a.rotation.angle_between(b.rotation);
                moving[k] = alive[k] && (shift > REST_SHIFT_MM || turn > REST_TURN_RAD);
                runaway[k] = alive[k] && (shift > RUNAWAY_SHIFT_MM || turn > RUNAWAY_TURN_RAD);
            }
            previous = now;
            if step >= min_steps && !moving.iter().any(|&m| m) {
                break;
            }
        }
    }
    runaway
}

/// A uniform rotation, or upright with a random yaw.
fn start_rotation(scene: &SceneSetup, rng: &mut ChaCha8Rng) -> DMat3 {
    if scene.upright {
        DMat3::from_rotation_z(rng.random_range(-std::f64::consts::PI..std::f64::consts::PI))
    } else {
        random_rotation(rng)
    }
}

/// Random start poses above the placement area, no two overlapping: uniform rotation (or
/// upright with a random yaw), lowest point at a height drawn from `drop_height_mm`. An
/// object that finds no free spot in `max_tries` starts above everything placed so far.
fn start_poses(
    scene: &SceneSetup,
    hulls: &[ModelHull],
    models: &[usize],
    rng: &mut ChaCha8Rng,
) -> Vec<(usize, Pose)> {
    let [ax, ay] = scene.placement_area_mm.map(|a| a.abs() / 2.0);
    let [sx, sy] = scene.support_size_mm.map(|a| a.abs() / 2.0);
    let mut placed: Vec<(usize, Pose)> = Vec::new();
    for &m in models {
        let hull = &hulls[m];
        let mut chosen = None;
        let mut last_r = DMat3::IDENTITY;
        for _ in 0..scene.max_tries.max(1) {
            let r = start_rotation(scene, rng);
            last_r = r;
            let h = uniform(rng, scene.physics.drop_height_mm).max(0.0);
            let pose = pose_at(hull, r, uniform_sym(rng, ax), uniform_sym(rng, ay), h + 1.0);
            if inside_support(hull, &pose, sx, sy)
                && !placed
                    .iter()
                    .any(|(o, p)| overlap(hull, &pose, &hulls[*o], p))
            {
                chosen = Some(pose);
                break;
            }
        }
        let pose = chosen.unwrap_or_else(|| {
            let top = placed
                .iter()
                .map(|(o, p)| z_extent(&hulls[*o], p).1)
                .fold(0.0, f64::max);
            pose_at(hull, last_r, 0.0, 0.0, top + 10.0)
        });
        placed.push((m, pose));
    }
    placed
}

/// The lowest point of each placed object above the ground or its nearest neighbour, mm: how
/// far it is from resting on something (0 when it touches).
pub fn support_gaps(hulls: &[ModelHull], placed: &[(usize, Pose)]) -> Vec<f64> {
    placed
        .iter()
        .enumerate()
        .map(|(i, (m, pose))| {
            let ground = z_extent(&hulls[*m], pose).0.max(0.0);
            placed
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, (o, p))| super::hulls::distance(&hulls[*m], pose, &hulls[*o], p))
                .fold(ground, f64::min)
        })
        .collect()
}
