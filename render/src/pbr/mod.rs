//! Physically based light transport, the parts that stand alone: the glTF 2.0
//! metallic-roughness surface model ([`principled`]) over a GGX microfacet distribution
//! ([`microfacet`]), each with importance sampling and the densities that multiple importance
//! sampling needs, environment lights with importance sampling ([`environment`]), point and
//! area emitters for next-event estimation ([`emitters`]), and the per-pixel low-discrepancy
//! samples ([`sobol`]); and the integrator that puts them together ([`path`]) over the
//! lights of a view ([`light_set`]).
//!
//! Directions live in the local shading frame: the surface normal is +z, `wo` points towards
//! the viewer and `wi` towards the light, both unit length and in the upper hemisphere where a
//! lobe is non-zero. A BSDF value is per steradian, without the cosine; a sampled weight is
//! `f * cos(wi) / pdf`.

pub mod emitters;
pub mod environment;
pub mod light_set;
pub mod microfacet;
pub mod path;
pub mod principled;
pub mod sobol;
