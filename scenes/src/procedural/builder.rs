//! A mesh under construction: parametric grids of vertices and loose triangles, parts placed
//! by rigid transforms, then one [`Mesh`].
//!
//! Every surface of the procedural objects is a grid `P[row][col]` (a revolved profile, a swept
//! section, a box face, an extruded wall), so one routine owns triangulation, winding and
//! normals. Grids of one part meet along rows and columns that are computed from the same
//! numbers, so shared borders are bit-identical: the mesh is watertight once positions are
//! welded, while the vertices stay split where normals (creases) or UVs (seams) differ.

use std::sync::Arc;

use glam::{Mat3, Vec2, Vec3};

use crate::mesh::{Mesh, Texture};

/// A rectangle of texture space, `u` right and `v` down (the image's top-left is `(0, 0)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct UvRect {
    pub u0: f32,
    pub v0: f32,
    pub u1: f32,
    pub v1: f32,
}

impl UvRect {
    pub const FULL: UvRect = UvRect::new(0.0, 0.0, 1.0, 1.0);

    pub const fn new(u0: f32, v0: f32, u1: f32, v1: f32) -> Self {
        UvRect { u0, v0, u1, v1 }
    }

    /// The point at fractions `(s, t)` of the rectangle (`s` along `u`, `t` along `v`).
    pub fn at(&self, s: f32, t: f32) -> Vec2 {
        Vec2::new(
            self.u0 + (self.u1 - self.u0) * s,
            self.v0 + (self.v1 - self.v0) * t,
        )
    }

    /// The sub-rectangle spanning fractions `s0..s1`, `t0..t1` of this one.
    pub fn sub(&self, s0: f32, t0: f32, s1: f32, t1: f32) -> UvRect {
        let a = self.at(s0, t0);
        let b = self.at(s1, t1);
        UvRect::new(a.x, a.y, b.x, b.y)
    }

    /// Cell `(i, j)` of an `nu` by `nv` split (column `i`, row `j`).
    pub fn cell(&self, i: usize, j: usize, nu: usize, nv: usize) -> UvRect {
        let (nu, nv) = (nu as f32, nv as f32);
        let (i, j) = (i as f32, j as f32);
        self.sub(i / nu, j / nv, (i + 1.0) / nu, (j + 1.0) / nv)
    }
}

/// A mesh being built. Lengths in millimetres.
#[derive(Debug, Clone, Default)]
pub(crate) struct Builder {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    uvs: Vec<Vec2>,
    triangles: Vec<[u32; 3]>,
}

impl Builder {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn vertex(&mut self, p: Vec3, n: Vec3, uv: Vec2) -> u32 {
        self.positions.push(p);
        self.normals.push(n);
        self.uvs.push(uv);
        (self.positions.len() - 1) as u32
    }

    /// Adds triangle `[a, b, c]` (counter-clockwise seen from outside) unless two of its
    /// corners coincide, as they do where a grid row collapses to a pole.
    pub fn triangle(&mut self, a: u32, b: u32, c: u32) {
        let [pa, pb, pc] = [a, b, c].map(|i| self.positions[i as usize]);
        if pa != pb && pb != pc && pa != pc {
            self.triangles.push([a, b, c]);
        }
    }

    /// Emits the grid `rows[i][j]` with UV `rect.at(col_t[j], row_t[i])`.
    ///
    /// Winding puts the front on the side of `dP/dcol x dP/drow`. With `periodic`, the last
    /// column repeats the first (a UV seam) and normals are smooth across it. A row whose
    /// points all coincide is a pole: its triangles are dropped where they degenerate, and its
    /// normal is the area-weighted mean of the triangles around it. Elsewhere normals come from
    /// central differences of unit steps, so uneven spacing does not tilt them, and a grid's
    /// border rows and columns take one-sided differences: grids meet at hard creases.
    pub fn grid(
        &mut self,
        rows: &[Vec<Vec3>],
        row_t: &[f32],
        col_t: &[f32],
        rect: UvRect,
        periodic: bool,
    ) {
        let nr = rows.len();
        let nc = col_t.len();
        debug_assert!(nr >= 2 && nc >= 2 && row_t.len() == nr);
        debug_assert!(rows.iter().all(|r| r.len() == nc));
        let unit = |a: Vec3, b: Vec3| (b - a).normalize_or_zero();
        let step = |prev: Option<Vec3>, here: Vec3, next: Option<Vec3>| {
            prev.map_or(Vec3::ZERO, |p| unit(p, here)) + next.map_or(Vec3::ZERO, |q| unit(here, q))
        };
        let pole = |i: usize| rows[i].iter().all(|&p| p == rows[i][0]);
        let base = self.positions.len() as u32;
        for i in 0..nr {
            for j in 0..nc {
                let (jm, jp) = if periodic {
                    let k = nc - 1;
                    (Some((j + k - 1) % k), Some((j + 1) % k))
                } else {
                    ((j > 0).then(|| j - 1), (j + 1 < nc).then_some(j + 1))
                };
                let here = rows[i][j];
                let dc = step(jm.map(|m| rows[i][m]), here, jp.map(|m| rows[i][m]));
                let prev = (i > 0).then(|| rows[i - 1][j]);
                let next = rows.get(i + 1).map(|r| r[j]);
                let dr = step(prev, here, next);
                let n = dc.cross(dr).normalize_or_zero();
                self.vertex(here, n, rect.at(col_t[j], row_t[i]));
            }
        }
        let first_tri = self.triangles.len();
        let id = |i: usize, j: usize| base + (i * nc + j) as u32;
        for i in 0..nr - 1 {
            for j in 0..nc - 1 {
                let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j + 1), id(i + 1, j));
                self.triangle(a, b, c);
                self.triangle(a, c, d);
            }
        }
        for i in (0..nr).filter(|&i| pole(i)) {
            let lo = id(i, 0);
            let hi = id(i, nc - 1);
            let mut sum = Vec3::ZERO;
            for t in &self.triangles[first_tri..] {
                if t.iter().any(|&v| (lo..=hi).contains(&v)) {
                    let [a, b, c] = t.map(|v| self.positions[v as usize]);
                    sum += (b - a).cross(c - a);
                }
            }
            let n = sum.normalize_or_zero();
            for v in lo..=hi {
                self.normals[v as usize] = n;
            }
        }
    }

    /// Appends `part` moved by the rigid transform `p -> rot * p + offset` (mm).
    pub fn append(&mut self, part: &Builder, rot: Mat3, offset: Vec3) {
        let base = self.positions.len() as u32;
        self.positions
            .extend(part.positions.iter().map(|&p| rot * p + offset));
        self.normals.extend(part.normals.iter().map(|&n| rot * n));
        self.uvs.extend_from_slice(&part.uvs);
        self.triangles
            .extend(part.triangles.iter().map(|t| t.map(|i| i + base)));
    }

    /// Appends `part` unmoved.
    pub fn merge(&mut self, part: &Builder) {
        self.append(part, Mat3::IDENTITY, Vec3::ZERO);
    }

    /// The finished mesh, moved so that its bounding-box centre is the origin.
    pub fn into_mesh(mut self, texture: Texture) -> Mesh {
        let mut min = Vec3::splat(f32::INFINITY);
        let mut max = Vec3::splat(f32::NEG_INFINITY);
        for &p in &self.positions {
            min = min.min(p);
            max = max.max(p);
        }
        let centre = (min + max) * 0.5;
        for p in &mut self.positions {
            *p -= centre;
        }
        Mesh {
            positions: self.positions,
            normals: self.normals,
            uvs: Some(self.uvs),
            colors: None,
            triangles: self.triangles,
            texture: Some(Arc::new(texture)),
            surface: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flat_grid_faces_the_cross_of_its_directions() {
        let mut b = Builder::new();
        let rows = vec![
            vec![Vec3::ZERO, Vec3::X],
            vec![Vec3::Y, Vec3::new(1.0, 1.0, 0.0)],
        ];
        b.grid(&rows, &[0.0, 1.0], &[0.0, 1.0], UvRect::FULL, false);
        assert_eq!(b.triangles.len(), 2);
        for t in &b.triangles {
            let [p, q, r] = t.map(|i| b.positions[i as usize]);
            assert!((q - p).cross(r - p).z > 0.0);
        }
        assert!(b.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
    }

    #[test]
    fn a_pole_row_drops_degenerate_triangles() {
        let mut b = Builder::new();
        let ring: Vec<Vec3> = (0..=4)
            .map(|j| {
                let a = (j % 4) as f32 * std::f32::consts::FRAC_PI_2;
                Vec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        let rows = vec![ring, vec![Vec3::Z; 5]];
        let cols: Vec<f32> = (0..=4).map(|j| j as f32 / 4.0).collect();
        b.grid(&rows, &[0.0, 1.0], &cols, UvRect::FULL, true);
        assert_eq!(
            b.triangles.len(),
            4,
            "one triangle per column, none degenerate"
        );
        assert!(
            (b.normals[5] - Vec3::Z).length() < 1e-6,
            "{:?}",
            b.normals[5]
        );
    }

    #[test]
    fn uv_rects_nest() {
        let r = UvRect::new(0.5, 0.0, 1.0, 0.5).cell(1, 0, 2, 2);
        assert_eq!(r, UvRect::new(0.75, 0.0, 1.0, 0.25));
    }
}
