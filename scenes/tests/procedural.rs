//! The built-in procedural objects: deterministic, valid, closed, outward, plausibly sized,
//! centred, textured, distinct, and honest about their symmetries.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use glam::{DVec3, Vec2, Vec3};
use scenes::Mesh;
use scenes::geometry::Pose;
use scenes::procedural::{builtin_shape, builtin_shape_names, builtin_shapes};

/// Vertex ids merged where positions are bit-identical (`-0.0` counts as `0.0`).
fn welded(m: &Mesh) -> Vec<u32> {
    let mut ids = HashMap::new();
    m.positions
        .iter()
        .map(|p| {
            let key = [p.x, p.y, p.z].map(|c| (c + 0.0).to_bits());
            let next = ids.len() as u32;
            *ids.entry(key).or_insert(next)
        })
        .collect()
}

fn welded_triangles(m: &Mesh) -> Vec<[u32; 3]> {
    let w = welded(m);
    m.triangles
        .iter()
        .map(|t| t.map(|i| w[i as usize]))
        .collect()
}

fn corners(m: &Mesh, t: &[u32; 3]) -> [Vec3; 3] {
    t.map(|i| m.positions[i as usize])
}

/// Each undirected edge of the welded mesh: the triangles using it in each direction.
fn edge_uses(tris: &[[u32; 3]]) -> BTreeMap<(u32, u32), (u32, u32)> {
    let mut uses = BTreeMap::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = uses.entry((a.min(b), a.max(b))).or_insert((0, 0));
            if a < b {
                e.0 += 1;
            } else {
                e.1 += 1;
            }
        }
    }
    uses
}

/// Connected components of the welded mesh, as a component id per triangle.
fn components(tris: &[[u32; 3]]) -> Vec<usize> {
    let n = tris.iter().flatten().max().map_or(0, |&m| m as usize + 1);
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for t in tris {
        for k in 1..3 {
            let (a, b) = (
                find(&mut parent, t[0] as usize),
                find(&mut parent, t[k] as usize),
            );
            parent[a] = b;
        }
    }
    tris.iter()
        .map(|t| find(&mut parent, t[0] as usize))
        .collect()
}

#[test]
fn names_are_unique_snake_case_and_cover_the_required_objects() {
    let names = builtin_shape_names();
    assert!(names.len() >= 8, "{names:?}");
    for required in [
        "can",
        "cracker_box",
        "sugar_box",
        "bowl",
        "mug",
        "clamp",
        "drill",
        "banana",
        "brick",
    ] {
        assert!(
            names.contains(&required),
            "{required} missing from {names:?}"
        );
    }
    for (i, n) in names.iter().enumerate() {
        assert!(!names[..i].contains(n), "{n} twice");
        assert!(
            n.chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
                && !n.starts_with('_')
                && !n.ends_with('_'),
            "{n} is not snake_case"
        );
    }
    assert!(builtin_shape("no_such_shape").is_none());
}

#[test]
fn shapes_are_deterministic_to_the_byte() {
    let a = builtin_shapes();
    let b = builtin_shapes();
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x, y, "{}", x.name);
        let bytes = |s: &scenes::procedural::BuiltinShape| {
            s.mesh.texture.as_ref().unwrap().image.as_raw().clone()
        };
        assert_eq!(bytes(x), bytes(y), "{}", x.name);
        assert_eq!(
            builtin_shape(x.name).as_ref(),
            Some(x),
            "builtin_shape({})",
            x.name
        );
    }
    assert_eq!(
        a.iter().map(|s| s.name).collect::<Vec<_>>(),
        builtin_shape_names()
    );
}

#[test]
fn meshes_are_valid_closed_and_outward() {
    for s in builtin_shapes() {
        let m = &s.mesh;
        let finished = m.clone().finish(Path::new(s.name)).unwrap();
        assert_eq!(
            &finished, m,
            "{}: finish should keep the built normals",
            s.name
        );
        assert!(
            m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4),
            "{}",
            s.name
        );

        let tris = welded_triangles(m);
        for (f, t) in tris.iter().enumerate() {
            assert!(
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
                "{} face {f} repeats a vertex",
                s.name
            );
            assert!(
                m.triangle_area(&m.triangles[f]) > 1e-5,
                "{} face {f} is degenerate",
                s.name
            );
        }
        for (e, (fwd, back)) in edge_uses(&tris) {
            assert!(
                fwd == 1 && back == 1,
                "{}: edge {e:?} used {fwd} + {back} times",
                s.name
            );
        }

        let comp = components(&tris);
        let mut volume: BTreeMap<usize, f64> = BTreeMap::new();
        for (t, c) in m.triangles.iter().zip(&comp) {
            let [a, b, cc] = corners(m, t).map(|p| p.as_dvec3());
            *volume.entry(*c).or_default() += a.dot(b.cross(cc)) / 6.0;
        }
        assert!(
            volume.values().all(|&v| v > 100.0),
            "{}: part volumes {volume:?} mm³",
            s.name
        );

        let (mut agree, mut total, mut flipped) = (0.0, 0.0, 0);
        for t in &m.triangles {
            let [a, b, c] = corners(m, t);
            let g = (b - a).cross(c - a);
            let n: Vec3 = t.iter().map(|&i| m.normals[i as usize]).sum();
            let d = g.normalize().dot(n.normalize()) as f64;
            let area = 0.5 * g.length() as f64;
            agree += d * area;
            total += area;
            flipped += usize::from(d < 0.0);
        }
        assert!(
            agree / total > 0.9,
            "{}: normals agree {:.3}",
            s.name,
            agree / total
        );
        assert_eq!(
            flipped, 0,
            "{}: triangles whose normals oppose their winding",
            s.name
        );
    }
}

#[test]
fn sizes_are_plausible_centred_and_distinct() {
    let shapes = builtin_shapes();
    let mut sorted_sizes = Vec::new();
    for s in &shapes {
        let bb = s.mesh.aabb();
        let size = bb.size();
        assert!(
            bb.center().abs().max_element() < 1e-3,
            "{}: centre {:?}",
            s.name,
            bb.center()
        );
        assert!(
            size.min_element() >= 15.0 && size.max_element() <= 260.0,
            "{}: size {size:?} mm is not a tabletop object",
            s.name
        );
        let mut v = size.to_array();
        v.sort_by(f32::total_cmp);
        sorted_sizes.push((s.name, v));
    }
    for (i, (a, sa)) in sorted_sizes.iter().enumerate() {
        for (b, sb) in &sorted_sizes[..i] {
            let gap = (0..3).map(|k| (sa[k] - sb[k]).abs()).fold(0.0, f32::max);
            assert!(
                gap > 5.0,
                "{a} and {b} have nearly the same extents {sa:?} {sb:?}"
            );
        }
    }
    // Two that follow YCB closely: the master chef can and the cracker box.
    let size = |n: &str| builtin_shape(n).unwrap().mesh.aabb().size();
    assert!(
        (size("can") - Vec3::new(102.0, 102.0, 140.0))
            .abs()
            .max_element()
            < 1.0
    );
    assert!(
        (size("cracker_box") - Vec3::new(60.0, 158.0, 210.0))
            .abs()
            .max_element()
            < 1e-3
    );
    let upright = size("mug");
    assert!(
        upright.z > 80.0 && upright.x > upright.y,
        "mug {upright:?}: handle along +X"
    );
}

#[test]
fn every_shape_is_textured_with_uvs_in_range() {
    for s in builtin_shapes() {
        let m = &s.mesh;
        let uvs = m
            .uvs
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no UVs", s.name));
        assert_eq!(uvs.len(), m.positions.len());
        assert!(
            uvs.iter()
                .all(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y)),
            "{}",
            s.name
        );
        let tex = m
            .texture
            .as_ref()
            .unwrap_or_else(|| panic!("{} has no texture", s.name));
        let (w, h) = tex.image.dimensions();
        assert!(
            (64..=1024).contains(&w) && (64..=1024).contains(&h),
            "{}: {w}x{h}",
            s.name
        );
        let mut colours: Vec<[u8; 3]> = tex.image.pixels().map(|p| p.0).collect();
        colours.sort();
        colours.dedup();
        assert!(
            colours.len() >= 8,
            "{}: only {} colours",
            s.name,
            colours.len()
        );
    }
}

#[test]
fn triangle_counts_stay_small() {
    for s in builtin_shapes() {
        let n = s.mesh.triangles.len();
        eprintln!(
            "{:12} {:6} triangles {:6} vertices",
            s.name,
            n,
            s.mesh.positions.len()
        );
        assert!((12..20_000).contains(&n), "{}: {n} triangles", s.name);
    }
}

/// The point at barycentrics `(u, v)` of triangle `t` and its colour.
fn sample(m: &Mesh, t: usize, u: f32, v: f32) -> (Vec3, [u8; 3]) {
    let [a, b, c] = corners(m, &m.triangles[t]);
    (
        a + (b - a) * u + (c - a) * v,
        m.color_at(t, u, v, [0, 0, 0]),
    )
}

/// The colour of the surface at `p` (within `tol` mm of a triangle with normal `n`).
fn colour_at_point(m: &Mesh, p: Vec3, n: Vec3, tol: f32) -> Option<[u8; 3]> {
    m.triangles.iter().enumerate().find_map(|(f, t)| {
        let [a, b, c] = corners(m, t);
        let g = (b - a).cross(c - a);
        if g.normalize().dot(n) < 0.999 || g.normalize().dot(p - a).abs() > tol {
            return None;
        }
        // Barycentrics by areas in the triangle's plane.
        let (e1, e2, q) = (b - a, c - a, p - a);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (dq1, dq2) = (q.dot(e1), q.dot(e2));
        let den = d11 * d22 - d12 * d12;
        let u = (d22 * dq1 - d12 * dq2) / den;
        let v = (d11 * dq2 - d12 * dq1) / den;
        (u >= -1e-4 && v >= -1e-4 && u + v <= 1.0 + 1e-4).then(|| m.color_at(f, u, v, [0, 0, 0]))
    })
}

/// The fraction of sampled surface points whose colour a symmetry `pose` preserves.
fn appearance_kept(m: &Mesh, pose: &Pose, stride: usize) -> f64 {
    let r = pose.r.as_mat3();
    let t = pose.t_mm.as_vec3();
    let (mut kept, mut total) = (0, 0);
    for f in (0..m.triangles.len()).step_by(stride) {
        let [a, b, c] = corners(m, &m.triangles[f]);
        let n = (b - a).cross(c - a).normalize();
        // Irregular barycentrics keep the samples off texel borders, where rounding decides.
        for (u, v) in [(0.2137, 0.3119), (0.6071, 0.2473), (0.1533, 0.6927)] {
            let (p, colour) = sample(m, f, u, v);
            total += 1;
            if colour_at_point(m, r * p + t, r * n, 1e-3) == Some(colour) {
                kept += 1;
            }
        }
    }
    kept as f64 / total as f64
}

#[test]
fn declared_symmetries_hold_and_undeclared_ones_are_broken() {
    let brick = builtin_shape("brick").unwrap();
    assert_eq!(brick.symmetries_discrete.len(), 1);
    let sym = brick.symmetries_discrete[0];
    assert!(sym.orthonormality_error() < 1e-12 && sym.r.determinant() > 0.0);
    assert_eq!(
        sym.transform_point(DVec3::new(1.0, 2.0, 3.0)),
        DVec3::new(-1.0, -2.0, 3.0)
    );
    let kept = appearance_kept(&brick.mesh, &sym, 1);
    assert!(
        kept == 1.0,
        "the brick's half turn keeps {kept:.3} of its look"
    );

    // The can's shape has the same half turn; its label must break it.
    let can = builtin_shape("can").unwrap();
    assert!(can.symmetries_discrete.is_empty() && can.symmetries_continuous.is_empty());
    let kept = appearance_kept(&can.mesh, &sym, 7);
    assert!(
        kept < 0.8,
        "the can's half turn keeps {kept:.3} of its look"
    );

    // The bowl: continuous about Z; its texture is constant around (along u).
    let bowl = builtin_shape("bowl").unwrap();
    assert_eq!(bowl.symmetries_continuous.len(), 1);
    assert_eq!(bowl.symmetries_continuous[0].axis, [0.0, 0.0, 1.0]);
    let img = &bowl.mesh.texture.as_ref().unwrap().image;
    for (y, row) in img.rows().enumerate() {
        let row: Vec<_> = row.collect();
        assert!(
            row.iter().all(|p| *p == row[0]),
            "bowl texture row {y} varies around"
        );
    }
    let bb = bowl.mesh.aabb();
    assert!(
        Vec2::new(bb.center().x, bb.center().y).length() < 1e-3,
        "the axis is off the origin"
    );

    for s in builtin_shapes() {
        if !["bowl", "brick"].contains(&s.name) {
            assert!(
                s.symmetries_discrete.is_empty() && s.symmetries_continuous.is_empty(),
                "{}",
                s.name
            );
        }
    }
}
