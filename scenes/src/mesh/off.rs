//! Reader for the OFF (Object File Format) meshes of ModelNet.
//!
//! Layout: a line `OFF`, then `nv nf ne`, then `nv` lines `x y z`, then `nf` lines
//! `k i0 .. i(k-1) [colour]`. Polygons are fan-triangulated and per-face colours ignored. `#`
//! starts a comment; blank lines are skipped. ModelNet40 ships many files whose first line is
//! `OFF3514 3546 0` (the counts glued to the keyword); that form is accepted too, as is
//! `OFF 3514 3546 0`. Every error names the line (1-based) it is about.

use std::path::Path;

use glam::Vec3;

use super::Mesh;
use crate::error::{Error, Result};

/// Reads an OFF file. The mesh is not yet validated; [`Mesh::load`] calls [`Mesh::finish`].
pub fn load(path: &Path) -> Result<Mesh> {
    let text = crate::io::read_text(path)?;
    parse(path, &text)
}

/// Parses OFF text; `path` is only used in error messages.
pub fn parse(path: &Path, text: &str) -> Result<Mesh> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let last_line = text.lines().count();
    let err = |line: usize, msg: String| Error::format(path, format!("line {line}"), msg);

    let (header_line, header) = lines
        .next()
        .ok_or_else(|| err(1, "the file is empty; expected the keyword OFF".into()))?;
    let Some(rest) = header.strip_prefix("OFF") else {
        let word = header.split_whitespace().next().unwrap_or("");
        let hint = if word.ends_with("OFF") {
            " (colour/normal variants such as COFF or NOFF are not supported)"
        } else {
            ""
        };
        return Err(err(
            header_line,
            format!("found {word:?}; expected the keyword OFF{hint}"),
        ));
    };
    let (count_line, counts) = if rest.trim().is_empty() {
        lines.next().ok_or_else(|| {
            err(
                last_line + 1,
                "the file ends after OFF; expected the counts `vertices faces edges`".into(),
            )
        })?
    } else {
        (header_line, rest.trim())
    };
    let counts: Vec<&str> = counts.split_whitespace().collect();
    if !(2..=3).contains(&counts.len()) {
        return Err(err(
            count_line,
            format!(
                "found {} values; expected the counts `vertices faces edges`",
                counts.len()
            ),
        ));
    }
    let count = |s: &str, what: &str| {
        s.parse::<usize>().map_err(|_| {
            err(
                count_line,
                format!("{what} count {s:?} is not a non-negative integer"),
            )
        })
    };
    let nv = count(counts[0], "vertex")?;
    let nf = count(counts[1], "face")?;

    let truncated = |what: &str, got: usize, want: usize| {
        err(
            last_line + 1,
            format!(
                "the file ends after {got} of the {want} {what} declared on line {count_line} \
                 (truncated file or wrong counts)"
            ),
        )
    };

    // The counts come from the file: cap the preallocation so a corrupt header cannot ask for
    // gigabytes before the (short) body proves it wrong.
    let mut positions = Vec::with_capacity(nv.min(1 << 20));
    for i in 0..nv {
        let (line, l) = lines.next().ok_or_else(|| truncated("vertices", i, nv))?;
        let mut xyz = [0f32; 3];
        let mut tokens = l.split_whitespace();
        for (axis, v) in xyz.iter_mut().enumerate() {
            let tok = tokens.next().ok_or_else(|| {
                err(
                    line,
                    format!("vertex {i} has {axis} coordinates; expected x y z"),
                )
            })?;
            *v = tok.parse().map_err(|_| {
                err(
                    line,
                    format!("vertex {i}: {tok:?} is not a number; expected x y z"),
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    line,
                    format!("vertex {i}: coordinate {tok:?} is not finite"),
                ));
            }
        }
        if tokens.next().is_some() {
            // Extra values mean a COFF-style file or wrong counts (a face line read as a vertex).
            return Err(err(
                line,
                format!("vertex {i} has more than 3 values; expected x y z"),
            ));
        }
        positions.push(Vec3::from_array(xyz));
    }

    let mut triangles = Vec::with_capacity(nf.min(1 << 20));
    let mut corners = Vec::new();
    for f in 0..nf {
        let (line, l) = lines.next().ok_or_else(|| truncated("faces", f, nf))?;
        let mut tokens = l.split_whitespace();
        let k_tok = tokens.next().unwrap_or("");
        let k: usize = k_tok.parse().map_err(|_| {
            err(
                line,
                format!("face {f}: corner count {k_tok:?} is not a non-negative integer"),
            )
        })?;
        if k < 3 {
            return Err(err(
                line,
                format!("face {f} has {k} corners; expected at least 3"),
            ));
        }
        corners.clear();
        for c in 0..k {
            let tok = tokens.next().ok_or_else(|| {
                err(
                    line,
                    format!("face {f} lists {c} of its {k} vertex indices"),
                )
            })?;
            let idx: usize = tok.parse().map_err(|_| {
                err(
                    line,
                    format!("face {f}: vertex index {tok:?} is not a non-negative integer"),
                )
            })?;
            if idx >= nv {
                return Err(err(
                    line,
                    format!(
                        "face {f}: vertex index {idx} is past the vertex list (expected < {nv})"
                    ),
                ));
            }
            corners.push(idx as u32);
        }
        // Anything after the indices is an optional face colour, which we do not use.
        for j in 1..k - 1 {
            triangles.push([corners[0], corners[j], corners[j + 1]]);
        }
    }
    if let Some((line, _)) = lines.next() {
        return Err(err(
            line,
            format!(
                "unexpected data after the {nv} vertices and {nf} faces declared on line \
                 {count_line} (wrong counts?)"
            ),
        ));
    }
    Ok(Mesh {
        positions,
        triangles,
        ..Default::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(text: &str) -> Result<Mesh> {
        parse(Path::new("t.off"), text)
    }

    #[test]
    fn quads_are_fanned_and_comments_skipped() {
        let m = parse_str(
            "OFF\n# a comment\n\n4 1 0\n0 0 0\n1 0 0\n1 1 0 # trailing\n0 1 0\n4 0 1 2 3 255 0 0\n",
        )
        .unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        let glued = parse_str("OFF4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n").unwrap();
        assert_eq!(glued, m);
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("", "line 1", "expected the keyword OFF"),
            ("COFF\n1 0 0\n", "line 1", "COFF"),
            ("OFF\n3 x 0\n", "line 2", "face count"),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n",
                "line 5",
                "2 of the 3 vertices",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 a 0\n0 1 0\n3 0 1 2\n",
                "line 4",
                "not a number",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 inf 0\n0 1 0\n3 0 1 2\n",
                "line 4",
                "not finite",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
                "line 6",
                "index 7",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n",
                "line 6",
                "2 of its 3",
            ),
            (
                "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n",
                "line 7",
                "after",
            ),
        ];
        for (text, place, what) in cases {
            let e = parse_str(text).unwrap_err().to_string();
            assert!(
                e.contains("t.off") && e.contains(place) && e.contains(what),
                "{text:?}: {e}"
            );
        }
    }
}
