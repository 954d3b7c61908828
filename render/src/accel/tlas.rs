//! Top level: a BVH over the instance bounding boxes of one scene.

use std::time::Duration;

use glam::{Affine3A, Vec2, Vec3A};
use obvhs::BvhBuildParams;
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::ray::{Ray, RayHit};

use super::{Blas, LANES, RayPacket};

/// One placed copy of a mesh.
#[derive(Debug, Clone, Copy)]
pub struct Instance {
    /// Index of the mesh's [`Blas`] in the list given to [`SceneAccel::build`].
    pub blas: usize,
    /// Rigid model-to-world transform (mm). Must not scale: hits keep their `t` only then.
    pub model_to_world: Affine3A,
}

/// A closest hit in the scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Ray parameter; z-depth in mm for camera rays with z = 1 directions.
    pub t: f32,
    /// Index into the scene's instance list.
    pub instance: u32,
    /// Triangle index in the instance's mesh.
    pub triangle: u32,
    /// Barycentric weights of the triangle's vertices 1 and 2.
    pub uv: Vec2,
}

/// The instances of one scene over shared per-mesh BVHs.
pub struct SceneAccel<'a> {
    blases: Vec<&'a Blas>,
    instances: Vec<Instance>,
    world_to_model: Vec<Affine3A>,
    /// World-space bounding box of each instance (mm).
    world_bounds: Vec<Aabb>,
    /// Instances in TLAS order (the TLAS's primitive ids index this).
    order: Vec<u32>,
    tlas: Bvh2,
}

impl<'a> SceneAccel<'a> {
    /// Builds the top level over `instances` (about 0.1 ms for 20 instances).
    /// `blases` may mix run-wide BVHs (object models) and per-scene ones (the support surface).
    pub fn build(blases: Vec<&'a Blas>, instances: Vec<Instance>) -> SceneAccel<'a> {
        let boxes: Vec<Aabb> = instances
            .iter()
            .map(|inst| transformed_aabb(&blases[inst.blas].bounds(), &inst.model_to_world))
            .collect();
        let tlas = build_bvh2(
            &boxes,
            BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let order = tlas.primitive_indices.clone();
        let world_to_model = instances
            .iter()
            .map(|i| i.model_to_world.inverse())
            .collect();
        SceneAccel {
            blases,
            instances,
            world_to_model,
            world_bounds: boxes,
            order,
            tlas,
        }
    }

    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// The mesh BVH that instance `i` places.
    pub fn blas_of(&self, i: usize) -> &Blas {
        self.blases[self.instances[i].blas]
    }

    /// World-space bounding box of instance `i` (mm).
    pub fn world_bounds(&self, i: usize) -> Aabb {
        self.world_bounds[i]
    }

    fn to_model(&self, instance: usize, ray: &Ray) -> Ray {
        let m = &self.world_to_model[instance];
        Ray::new(
            m.transform_point3a(ray.origin),
            m.transform_vector3a(ray.direction),
            ray.tmin,
            ray.tmax,
        )
    }

    /// Closest hit over all instances.
    pub fn closest(&self, ray: &Ray) -> Option<Hit> {
        if self.instances.is_empty() {
            return None;
        }
        let mut best: Option<Hit> = None;
        let mut hit = RayHit::none();
        self.tlas.ray_traverse(*ray, &mut hit, |r, id| {
            let inst = self.order[id] as usize;
            let local = self.to_model(inst, r);
            match self.blases[self.instances[inst].blas].closest(&local) {
                Some(h) => {
                    best = Some(Hit {
                        t: h.t,
                        instance: inst as u32,
                        triangle: h.triangle,
                        uv: h.uv,
                    });
                    h.t
                }
                None => f32::INFINITY,
            }
        });
        best
    }

    /// Closest hit on one instance alone (amodal masks trace each object by itself).
    pub fn closest_on(&self, instance: usize, ray: &Ray) -> Option<Hit> {
        let local = self.to_model(instance, ray);
        self.blases[self.instances[instance].blas]
            .closest(&local)
            .map(|h| Hit {
                t: h.t,
                instance: instance as u32,
                triangle: h.triangle,
                uv: h.uv,
            })
    }

    /// [`SceneAccel::closest_on`] for every active lane of `packet` (world frame).
    pub fn closest_on_packet(&self, instance: usize, packet: &RayPacket) -> [Option<Hit>; LANES] {
        let local = packet.transformed(&self.world_to_model[instance]);
        self.blases[self.instances[instance].blas]
            .closest_packet(&local)
            .map(|h| {
                h.map(|h| Hit {
                    t: h.t,
                    instance: instance as u32,
                    triangle: h.triangle,
                    uv: h.uv,
                })
            })
    }

    /// [`SceneAccel::hits_instance`] for every active lane of `packet` (world frame).
    pub fn hits_instance_packet(&self, instance: usize, packet: &RayPacket) -> [bool; LANES] {
        let local = packet.transformed(&self.world_to_model[instance]);
        self.blases[self.instances[instance].blas].occluded_packet(&local)
    }

    /// Whether `ray` hits instance `instance` at all (any hit, cheaper than the closest).
    pub fn hits_instance(&self, instance: usize, ray: &Ray) -> bool {
        self.blases[self.instances[instance].blas].occluded(&self.to_model(instance, ray))
    }

    /// [`SceneAccel::occluded`] for every active lane of `packet` (world frame); inactive
    /// lanes report false. Instances are visited in order, each by the lanes that enter its
    /// box and are not yet blocked (an any-hit answer does not depend on the order).
    pub fn occluded_packet(&self, packet: &RayPacket) -> [bool; LANES] {
        let mut blocked = [false; LANES];
        let mut open = packet.active;
        for (inst, bounds) in self.world_bounds.iter().enumerate() {
            let mut entering = packet.entering(bounds);
            for (e, &o) in entering.iter_mut().zip(&open) {
                *e &= o;
            }
            if !entering.contains(&true) {
                continue;
            }
            let mut lanes = *packet;
            lanes.active = entering;
            let local = lanes.transformed(&self.world_to_model[inst]);
            let hit = self.blases[self.instances[inst].blas].occluded_packet(&local);
            for ((b, o), h) in blocked.iter_mut().zip(open.iter_mut()).zip(hit) {
                *b |= h;
                *o &= !h;
            }
            if !open.contains(&true) {
                break;
            }
        }
        blocked
    }

    /// Whether any instance blocks `ray` within its range (shadow rays).
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.instances.is_empty() {
            return false;
        }
        !self.tlas.ray_traverse_miss(*ray, |r, id| {
            let inst = self.order[id] as usize;
            if self.blases[self.instances[inst].blas].occluded(&self.to_model(inst, r)) {
                0.0f32.max(r.tmin)
            } else {
                f32::INFINITY
            }
        })
    }
}

/// The world-space box of a model-space box under a rigid transform (its 8 corners).
fn transformed_aabb(b: &Aabb, m: &Affine3A) -> Aabb {
    let mut out = Aabb::empty();
    for i in 0..8 {
        let corner = Vec3A::new(
            if i & 1 == 0 { b.min.x } else { b.max.x },
            if i & 2 == 0 { b.min.y } else { b.max.y },
            if i & 4 == 0 { b.min.z } else { b.max.z },
        );
        out.extend(m.transform_point3a(corner));
    }
    out
}
