//! `scene.xml` in Mitsuba 3's scene format.

use std::fmt::Write;

use glam::Vec3;
use scenes::preset::Preset;

use crate::pbr::emitters::Emitter;
use crate::pbr::light_set::LightSet;
use crate::pbr::principled::MetallicRoughness;
use crate::scene::{Material, View};

/// Where an instance's base colour comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum SurfaceColour {
    /// A texture file, relative to the scene folder.
    Texture(String),
    /// The PLY's `vertex_color` attribute.
    VertexColour,
    /// One linear colour.
    Constant(Vec3),
}

/// One instance as `scene.xml` refers to it.
#[derive(Debug, Clone)]
pub struct InstanceXml {
    /// The mesh file, relative to the scene folder.
    pub ply: String,
    pub colour: SurfaceColour,
    pub material: Material,
}

fn rgb(v: Vec3) -> String {
    format!("{:.9}, {:.9}, {:.9}", v.x, v.y, v.z)
}

/// The colour as a Mitsuba texture or spectrum named `name`.
fn colour_xml(name: &str, c: &SurfaceColour) -> String {
    match c {
        SurfaceColour::Texture(file) => format!(
            "<texture type=\"bitmap\" name=\"{name}\"><string name=\"filename\" value=\"{file}\"/>\
             <string name=\"filter_type\" value=\"nearest\"/><string name=\"wrap_mode\" value=\"repeat\"/></texture>"
        ),
        SurfaceColour::VertexColour => format!(
            "<texture type=\"mesh_attribute\" name=\"{name}\"><string name=\"name\" value=\"vertex_color\"/></texture>"
        ),
        SurfaceColour::Constant(v) => format!("<rgb name=\"{name}\" value=\"{}\"/>", rgb(*v)),
    }
}

/// A two-sided BSDF: `diffuse` where pam's surface is exactly Lambertian (specular and
/// metallic 0), else `principled` with the same parameters.
fn bsdf_xml(inst: &InstanceXml) -> String {
    let m = MetallicRoughness::from_scene(Vec3::ONE, &inst.material);
    let inner = if m.is_lambertian() {
        format!(
            "<bsdf type=\"diffuse\">{}</bsdf>",
            colour_xml("reflectance", &inst.colour)
        )
    } else {
        format!(
            "<bsdf type=\"principled\">{}<float name=\"metallic\" value=\"{}\"/>\
             <float name=\"roughness\" value=\"{}\"/><float name=\"specular\" value=\"{}\"/>\
             <float name=\"spec_tint\" value=\"0\"/></bsdf>",
            colour_xml("base_color", &inst.colour),
            m.metallic,
            m.roughness,
            m.specular
        )
    };
    format!("<bsdf type=\"twosided\">{inner}</bsdf>")
}

/// A 4x4 row-major matrix for `<matrix value=...>`: columns `x`, `y`, `z`, translation `t`.
fn matrix(x: Vec3, y: Vec3, z: Vec3, t: Vec3) -> String {
    let rows = [
        [x.x, y.x, z.x, t.x],
        [x.y, y.y, z.y, t.y],
        [x.z, y.z, z.z, t.z],
        [0.0, 0.0, 0.0, 1.0],
    ];
    rows.iter()
        .flatten()
        .map(|v| format!("{v:.9}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn emitter_xml(e: &Emitter) -> String {
    const BLACK: &str = "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>";
    match *e {
        Emitter::Point {
            position,
            intensity,
        } => format!(
            "<emitter type=\"point\"><point name=\"position\" x=\"{}\" y=\"{}\" z=\"{}\"/>\
             <rgb name=\"intensity\" value=\"{}\"/></emitter>",
            position.x,
            position.y,
            position.z,
            rgb(intensity)
        ),
        Emitter::Quad {
            corner,
            edge_u,
            edge_v,
            radiance,
        } => {
            // Mitsuba's rectangle is [-1, 1]^2 in z = 0 facing +z.
            let n = edge_u.cross(edge_v).normalize();
            let centre = corner + 0.5 * (edge_u + edge_v);
            format!(
                "<shape type=\"rectangle\"><transform name=\"to_world\"><matrix value=\"{}\"/></transform>\
                 <emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter>{BLACK}</shape>",
                matrix(0.5 * edge_u, 0.5 * edge_v, n, centre),
                rgb(radiance)
            )
        }
        Emitter::Disc {
            centre,
            normal,
            radius,
            radiance,
        } => {
            let (t, b) = crate::shade::lights::orthonormal_basis(normal);
            let (t, b) = if t.cross(b).dot(normal) > 0.0 {
                (t, b)
            } else {
                (b, t)
            };
            format!(
                "<shape type=\"disk\"><transform name=\"to_world\"><matrix value=\"{}\"/></transform>\
                 <emitter type=\"area\"><rgb name=\"radiance\" value=\"{}\"/></emitter>{BLACK}</shape>",
                matrix(radius * t, radius * b, normal, centre),
                rgb(radiance)
            )
        }
    }
}

/// The camera: OpenCV's pose and intrinsics as Mitsuba's `perspective` sensor. Mitsuba's
/// continuous pixel coordinates put pixel `u`'s centre at `u + 0.5` where OpenCV's put it at
/// `u`, so the principal point lies `cx + 0.5 - W / 2` pixels right of the film's centre;
/// Mitsuba's offsets are fractions of the film's width and height, positive to the left and
/// up (checked by `render/reference/mitsuba_check.py`, which compares the rays).
fn sensor_xml(view: &View, spp: u32) -> String {
    let cam = &view.camera;
    let k = &cam.intrinsics;
    let (w, h) = (k.width as f64, k.height as f64);
    let fov = (2.0 * (w / (2.0 * k.fx)).atan()).to_degrees();
    let off_x = -(k.cx + 0.5 - w / 2.0) / w;
    let off_y = -(k.cy + 0.5 - h / 2.0) / h;
    let c2w = cam.camera_to_world();
    let origin = Vec3::from(c2w.translation);
    let forward = c2w.transform_vector3(Vec3::Z);
    let down = c2w.transform_vector3(Vec3::Y);
    let target = origin + forward * 1000.0;
    let up = -down;
    format!(
        "<sensor type=\"perspective\">\n  <float name=\"fov\" value=\"{fov:.9}\"/>\n  \
         <string name=\"fov_axis\" value=\"x\"/>\n  \
         <float name=\"principal_point_offset_x\" value=\"{off_x:.9}\"/>\n  \
         <float name=\"principal_point_offset_y\" value=\"{off_y:.9}\"/>\n  \
         <float name=\"near_clip\" value=\"1\"/>\n  <float name=\"far_clip\" value=\"100000\"/>\n  \
         <transform name=\"to_world\"><lookat origin=\"{}\" target=\"{}\" up=\"{}\"/></transform>\n  \
         <sampler type=\"independent\"><integer name=\"sample_count\" value=\"{spp}\"/></sampler>\n  \
         <film type=\"hdrfilm\"><integer name=\"width\" value=\"{}\"/><integer name=\"height\" value=\"{}\"/>\
         <string name=\"pixel_format\" value=\"rgb\"/><rfilter type=\"box\"/></film>\n</sensor>\n",
        rgb(origin),
        rgb(target),
        rgb(up),
        k.width,
        k.height
    )
}

/// The whole scene file.
pub fn scene_xml(
    preset: &Preset,
    view: &View,
    lights: &LightSet,
    instances: &[InstanceXml],
    spp: u32,
) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<!-- pam-render export-mitsuba; lengths in mm -->\n<scene version=\"3.0.0\">\n",
    );
    let _ = writeln!(
        s,
        "<integrator type=\"path\"><integer name=\"max_depth\" value=\"{}\"/>\
         <integer name=\"rr_depth\" value=\"5\"/><boolean name=\"hide_emitters\" value=\"false\"/></integrator>",
        preset.render.max_depth
    );
    s += &sensor_xml(view, spp);
    for inst in instances {
        let _ = writeln!(
            s,
            "<shape type=\"ply\"><string name=\"filename\" value=\"{}\"/>\
             <boolean name=\"face_normals\" value=\"false\"/>{}</shape>",
            inst.ply,
            bsdf_xml(inst)
        );
    }
    for e in lights.emitters() {
        s += &emitter_xml(e);
        s.push('\n');
    }
    if let Some(env) = lights.environment() {
        let _ = writeln!(
            s,
            "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"{}\"/></emitter>",
            rgb(env.radiance(Vec3::Z))
        );
    }
    s += "</scene>\n";
    s
}
