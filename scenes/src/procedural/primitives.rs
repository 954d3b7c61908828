//! Parametric primitives, each a closed surface: a profile revolved about +Z, a section swept
//! along a planar curve with flat caps, a polygon extruded along +Z, and a box with a texture
//! rectangle per face. Lengths in millimetres.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};

use super::builder::{Builder, UvRect};

/// One smooth run of a revolution profile: points `(r, z)` and the `v` fractions of the
/// texture rectangle it spans. Consecutive strips share their end points; the seam between
/// them is a hard crease.
pub(crate) struct Strip {
    pub points: Vec<Vec2>,
    pub v0: f32,
    pub v1: f32,
}

impl Strip {
    pub fn new(points: Vec<Vec2>, v0: f32, v1: f32) -> Self {
        Strip { points, v0, v1 }
    }
}

/// Fractions of the cumulative length along `points`, 0 at the first and 1 at the last.
fn length_fractions<T: Copy>(points: &[T], dist: impl Fn(T, T) -> f32) -> Vec<f32> {
    let mut acc = vec![0.0];
    for w in points.windows(2) {
        acc.push(acc[acc.len() - 1] + dist(w[0], w[1]));
    }
    let total = acc[acc.len() - 1].max(f32::MIN_POSITIVE);
    acc.iter().map(|a| a / total).collect()
}

/// `n + 1` points on the arc about `centre` from angle `a0` to `a1` (radians, in the `(r, z)`
/// or `(x, y)` plane).
pub(crate) fn arc(centre: Vec2, radius: f32, a0: f32, a1: f32, n: usize) -> Vec<Vec2> {
    (0..=n)
        .map(|k| {
            let a = a0 + (a1 - a0) * k as f32 / n as f32;
            centre + radius * Vec2::new(a.cos(), a.sin())
        })
        .collect()
}

/// Concatenates profile pieces that meet end to start (the shared points kept once) into one
/// smooth run, with the length fraction at which each piece starts, and 1 at the end.
pub(crate) fn join(pieces: &[Vec<Vec2>]) -> (Vec<Vec2>, Vec<f32>) {
    let mut out: Vec<Vec2> = Vec::new();
    let mut starts = Vec::new();
    for piece in pieces {
        starts.push(out.len().saturating_sub(1));
        let skip = usize::from(out.last().is_some_and(|l| l.distance(piece[0]) < 1e-4));
        out.extend_from_slice(&piece[skip..]);
    }
    starts.push(out.len() - 1);
    let f = length_fractions(&out, |a, b| a.distance(b));
    (out, starts.into_iter().map(|i| f[i]).collect())
}

/// Column fractions and unit directions of a ring of `segments` (the last repeats the first,
/// computed from the same angle so the seam is bit-identical).
fn ring(segments: usize) -> (Vec<f32>, Vec<Vec2>) {
    let t = (0..=segments).map(|j| j as f32 / segments as f32).collect();
    let dirs = (0..=segments)
        .map(|j| {
            let a = TAU * (j % segments) as f32 / segments as f32;
            Vec2::new(a.cos(), a.sin())
        })
        .collect();
    (t, dirs)
}

/// Revolves a profile about +Z. The profile runs from the bottom of the axis to the top with
/// the solid on its left (outward to the right of the direction of travel in the `(r, z)`
/// half-plane); points with `r == 0` become poles. `u` runs once around, from +X towards +Y.
pub(crate) fn revolve(b: &mut Builder, strips: &[Strip], segments: usize, rect: UvRect) {
    let (cols, dirs) = ring(segments);
    for strip in strips {
        let rows: Vec<Vec<Vec3>> = strip
            .points
            .iter()
            .map(|p| {
                dirs.iter()
                    .map(|d| {
                        if p.x == 0.0 {
                            Vec3::new(0.0, 0.0, p.y)
                        } else {
                            Vec3::new(p.x * d.x, p.x * d.y, p.y)
                        }
                    })
                    .collect()
            })
            .collect();
        let row_t: Vec<f32> = length_fractions(&strip.points, |a, b| a.distance(b))
            .into_iter()
            .map(|f| strip.v0 + (strip.v1 - strip.v0) * f)
            .collect();
        b.grid(&rows, &row_t, &cols, rect, true);
    }
}

/// Sweeps a closed section along the planar curve `path` whose plane has normal `binormal`,
/// closing both ends with flat caps. `section(s, dir)` gives the section point for arc-length
/// fraction `s` and ring direction `dir` as coordinates on `(binormal x tangent, binormal)`.
/// The tube takes `tube` (`u` around, `v` along), each cap `caps` (polar: `u` around, `v`
/// outwards).
pub(crate) fn sweep(
    b: &mut Builder,
    path: &[Vec3],
    binormal: Vec3,
    section: impl Fn(f32, Vec2) -> Vec2,
    segments: usize,
    tube: UvRect,
    caps: [UvRect; 2],
) {
    let (cols, dirs) = ring(segments);
    let s = length_fractions(path, |a, b| a.distance(b));
    let m = path.len();
    let rings: Vec<Vec<Vec3>> = (0..m)
        .map(|i| {
            let t = (path[(i + 1).min(m - 1)] - path[i.saturating_sub(1)]).normalize();
            let n = binormal.cross(t).normalize();
            let bn = t.cross(n);
            dirs.iter()
                .map(|&d| {
                    let q = section(s[i], d);
                    path[i] + q.x * n + q.y * bn
                })
                .collect()
        })
        .collect();
    b.grid(&rings, &s, &cols, tube, true);
    let pole = |c: Vec3| vec![c; segments + 1];
    b.grid(
        &[pole(path[0]), rings[0].clone()],
        &[0.0, 1.0],
        &cols,
        caps[0],
        true,
    );
    b.grid(
        &[rings[m - 1].clone(), pole(path[m - 1])],
        &[1.0, 0.0],
        &cols,
        caps[1],
        true,
    );
}

/// A polygon with rounded corners: `corners` counter-clockwise, each with a fillet radius
/// (0 keeps it sharp) sampled with `n` segments.
pub(crate) fn rounded_polygon(corners: &[(Vec2, f32)], n: usize) -> Vec<Vec2> {
    let k = corners.len();
    let mut out = Vec::new();
    for i in 0..k {
        let (p, r) = corners[i];
        if r <= 0.0 {
            out.push(p);
            continue;
        }
        let a = (corners[(i + k - 1) % k].0 - p).normalize();
        let c = (corners[(i + 1) % k].0 - p).normalize();
        let half = a.angle_to(c).abs() * 0.5;
        let centre = p + (a + c).normalize() * (r / half.sin());
        let (t0, t1) = (p + a * (r / half.tan()), p + c * (r / half.tan()));
        let a0 = (t0 - centre).to_angle();
        let mut sweep = (t1 - centre).to_angle() - a0;
        // The fillet turns the short way round, whichever way the corner turns.
        if sweep > PI {
            sweep -= TAU;
        } else if sweep < -PI {
            sweep += TAU;
        }
        out.extend(arc(centre, r, a0, a0 + sweep, n));
    }
    out
}

fn cross2(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon without collinear
/// neighbours, as index triples, counter-clockwise.
pub(crate) fn triangulate(poly: &[Vec2]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::with_capacity(poly.len().saturating_sub(2));
    while idx.len() > 3 {
        let m = idx.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (pa, pb, pc) = (poly[a], poly[b], poly[c]);
            cross2(pb - pa, pc - pb) > 0.0
                && idx.iter().all(|&o| {
                    o == a
                        || o == b
                        || o == c
                        || !(cross2(pb - pa, poly[o] - pa) >= 0.0
                            && cross2(pc - pb, poly[o] - pb) >= 0.0
                            && cross2(pa - pc, poly[o] - pc) >= 0.0)
                })
        });
        let Some(k) = ear else { break };
        out.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

/// Extrudes the counter-clockwise polygon `poly` (in XY) from `z0` to `z1` (mm). Wall vertices
/// where the outline turns by more than `crease_deg` are split (hard edges). Of the three
/// rectangles, the walls take `wall` (`u` along the outline, `v` from top to bottom), the caps
/// `top` and `bottom` by planar projection of the polygon's bounding box (`bottom` seen from
/// below).
pub(crate) fn extrude(
    b: &mut Builder,
    poly: &[Vec2],
    (z0, z1): (f32, f32),
    crease_deg: f32,
    [wall, top, bottom]: [UvRect; 3],
) {
    let k = poly.len();
    let turn = |i: usize| {
        let d0 = poly[i] - poly[(i + k - 1) % k];
        let d1 = poly[(i + 1) % k] - poly[i];
        d0.angle_to(d1).abs().to_degrees()
    };
    let creases: Vec<usize> = (0..k).filter(|&i| turn(i) > crease_deg).collect();
    // Walk the outline once, closing the loop on itself, cut at every crease.
    let start = creases.first().copied().unwrap_or(0);
    let order: Vec<usize> = (0..=k).map(|i| (start + i) % k).collect();
    let t_along = length_fractions(&order, |a, b| poly[a].distance(poly[b]));
    let mut run = vec![0];
    for pos in 1..=k {
        run.push(pos);
        if pos == k || creases.contains(&order[pos]) {
            let at = |z: f32| {
                run.iter()
                    .map(|&q| poly[order[q]].extend(z))
                    .collect::<Vec<_>>()
            };
            let cols: Vec<f32> = run.iter().map(|&q| t_along[q]).collect();
            b.grid(
                &[at(z0), at(z1)],
                &[1.0, 0.0],
                &cols,
                wall,
                creases.is_empty(),
            );
            run = vec![pos];
        }
    }
    let (mut lo, mut hi) = (poly[0], poly[0]);
    for &p in poly {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    let tris = triangulate(poly);
    for (z, n, rect) in [(z1, Vec3::Z, top), (z0, Vec3::NEG_Z, bottom)] {
        let base = poly
            .iter()
            .map(|&p| {
                let f = (p - lo) / (hi - lo);
                // Seen from below, +X runs to the left: mirror u so the image reads right.
                let s = if n.z > 0.0 { f.x } else { 1.0 - f.x };
                b.vertex(p.extend(z), n, rect.at(s, 1.0 - f.y))
            })
            .collect::<Vec<_>>();
        for t in &tris {
            let [p, q, r] = t.map(|i| base[i]);
            if n.z > 0.0 {
                b.triangle(p, q, r);
            } else {
                b.triangle(p, r, q);
            }
        }
    }
}

/// An axis-aligned box of half extents `half` about the origin, each face a grid of squares
/// of at most `step` mm (so vertex-based point samples cover it too). Faces in the order +X,
/// -X, +Y, -Y, +Z, -Z, each with its rectangle upright: side faces have `u` along
/// `Z x normal` and `v` down -Z; the top has `u` along +X and `v` along -Y, the bottom `u`
/// along +X and `v` along +Y. Rotating the box half a turn about Z maps each side face's UVs
/// onto the opposite face's unchanged, and the top's and bottom's onto themselves
/// point-mirrored.
pub(crate) fn cuboid(b: &mut Builder, half: Vec3, faces: [UvRect; 6], step: f32) {
    let n: [usize; 3] = std::array::from_fn(|a| ((2.0 * half[a] / step).ceil() as usize).max(1));
    // One table of coordinates per axis, read forwards or backwards by every face, so the
    // faces' shared edges are bit-identical.
    let table: [Vec<f32>; 3] = std::array::from_fn(|a| {
        (0..=n[a])
            .map(|k| match k {
                0 => -half[a],
                k if k == n[a] => half[a],
                k => -half[a] + 2.0 * half[a] * k as f32 / n[a] as f32,
            })
            .collect()
    });
    let axis = |v: Vec3| (0..3).find(|&a| v[a] != 0.0).unwrap_or(2);
    let axes = [
        (Vec3::X, Vec3::Y),
        (Vec3::NEG_X, Vec3::NEG_Y),
        (Vec3::Y, Vec3::NEG_X),
        (Vec3::NEG_Y, Vec3::X),
        (Vec3::Z, Vec3::X),
        (Vec3::NEG_Z, Vec3::X),
    ];
    for ((normal, right), rect) in axes.into_iter().zip(faces) {
        let up = normal.cross(right);
        let (an, ar, au) = (axis(normal), axis(right), axis(up));
        let coord = |a: usize, dir: Vec3, k: usize| {
            if dir[a] > 0.0 {
                table[a][k]
            } else {
                table[a][n[a] - k]
            }
        };
        let rows: Vec<Vec<Vec3>> = (0..=n[au])
            .map(|i| {
                (0..=n[ar])
                    .map(|j| {
                        let mut p = Vec3::ZERO;
                        p[an] = if normal[an] > 0.0 {
                            half[an]
                        } else {
                            -half[an]
                        };
                        p[ar] = coord(ar, right, j);
                        p[au] = coord(au, up, i);
                        p
                    })
                    .collect()
            })
            .collect();
        let row_t: Vec<f32> = (0..=n[au]).map(|i| 1.0 - i as f32 / n[au] as f32).collect();
        let col_t: Vec<f32> = (0..=n[ar]).map(|j| j as f32 / n[ar] as f32).collect();
        b.grid(&rows, &row_t, &col_t, rect, false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ear_clipping_covers_a_concave_polygon() {
        // An L shape: area 3.
        let l = [
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ]
        .map(|(x, y)| Vec2::new(x, y));
        let tris = triangulate(&l);
        assert_eq!(tris.len(), 4);
        let area: f32 = tris
            .iter()
            .map(|t| 0.5 * cross2(l[t[1]] - l[t[0]], l[t[2]] - l[t[0]]))
            .sum();
        assert!((area - 3.0).abs() < 1e-6, "{area}");
        assert!(
            tris.iter()
                .all(|t| cross2(l[t[1]] - l[t[0]], l[t[2]] - l[t[0]]) > 0.0)
        );
    }

    #[test]
    fn fillets_stay_inside_the_corner() {
        let square = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
            .map(|(x, y)| (Vec2::new(x, y), 2.0));
        let p = rounded_polygon(&square, 4);
        assert_eq!(p.len(), 20);
        assert!(p.iter().all(|q| q.x >= -1e-4 && q.x <= 10.0001));
        // The first fillet starts on the left edge and ends on the bottom edge.
        assert!(
            p[0].x.abs() < 1e-4 && (p[0].y - 2.0).abs() < 1e-4,
            "{:?}",
            p[0]
        );
        assert!(
            (p[4].x - 2.0).abs() < 1e-4 && p[4].y.abs() < 1e-4,
            "{:?}",
            p[4]
        );
    }
}
