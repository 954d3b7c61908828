//! The BOP results CSV: pose estimates as bop_toolkit's `inout.load_bop_results` reads them
//! (`docs/bop_challenge_*` "Format of results").
//!
//! ```text
//! scene_id,im_id,obj_id,score,R,t,time
//! 48,1,1,0.95,0.1 0.2 ... (9 values),-12.5 30.0 810.25,0.071
//! ```
//!
//! - `R`: the model-to-camera rotation, 9 space-separated values, row-major;
//! - `t`: the translation, 3 space-separated values in **millimetres**;
//! - `time`: seconds spent on the whole image, `-1` when unknown. BOP requires the same time
//!   for every estimate of an image; both the writer and the reader check it, as bop_toolkit's
//!   evaluation does.
//!
//! Floats are written in Rust's shortest round-trip form, so a file read back gives the same
//! bits. Nothing is ever quoted (bop_toolkit splits lines on commas). The header line is
//! required on reading: bop_toolkit would take a header-less first line as data, but such a
//! file is almost always something else, and saying so is more useful.

use std::collections::HashMap;
use std::path::Path;

use crate::error::{Error, Result};
use crate::geometry::Pose;

/// The header line, exactly as bop_toolkit writes and expects it.
pub const RESULTS_HEADER: &str = "scene_id,im_id,obj_id,score,R,t,time";

/// The columns, in file order (also the names used in error messages).
const COLUMNS: [&str; 7] = ["scene_id", "im_id", "obj_id", "score", "R", "t", "time"];

/// One pose estimate: one line of a results CSV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    pub scene_id: u32,
    pub im_id: u32,
    /// The object id (`obj_{obj_id:06}.ply` in the models folder).
    pub obj_id: u32,
    /// Confidence; higher is better. BOP uses it to rank estimates of the same object.
    pub score: f64,
    /// Model to camera, translation in millimetres.
    pub pose: Pose,
    /// Seconds spent on the image this estimate belongs to, `-1` when unknown.
    pub time_s: f64,
}

/// Writes `estimates` to `path` atomically, header first, in the given order.
///
/// Fails, writing nothing, when a value is not finite (bop_toolkit cannot read `NaN`) or when
/// two estimates of the same image have different times.
pub fn write_results(path: &Path, estimates: &[PoseEstimate]) -> Result<()> {
    let mut times: HashMap<(u32, u32), (usize, f64)> = HashMap::new();
    for (i, e) in estimates.iter().enumerate() {
        let what = |field: &str| {
            format!(
                "{}: estimate {i} (scene {}, image {}, object {}): {field}",
                path.display(),
                e.scene_id,
                e.im_id,
                e.obj_id
            )
        };
        let r = e.pose.r_row_major();
        let t = e.pose.t_mm.to_array();
        for (field, values) in [
            ("score", std::slice::from_ref(&e.score)),
            ("R", &r[..]),
            ("t", &t[..]),
            ("time", std::slice::from_ref(&e.time_s)),
        ] {
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(Error::Invalid(format!(
                    "{} is {v}; expected a finite number",
                    what(field)
                )));
            }
        }
        let (first, time) = *times.entry((e.scene_id, e.im_id)).or_insert((i, e.time_s));
        if time.to_bits() != e.time_s.to_bits() {
            return Err(Error::Invalid(format!(
                "{} is {}, but estimate {first} of the same image has {time}; BOP requires \
                 one time per image",
                what("time"),
                e.time_s
            )));
        }
    }
    let mut writer = csv::WriterBuilder::new()
        .quote_style(csv::QuoteStyle::Never)
        .from_writer(Vec::new());
    let io_err = |e: csv::Error| Error::Invalid(format!("{}: {e}", path.display()));
    writer.write_record(COLUMNS).map_err(io_err)?;
    for e in estimates {
        writer
            .write_record([
                e.scene_id.to_string(),
                e.im_id.to_string(),
                e.obj_id.to_string(),
                float(e.score),
                join(&e.pose.r_row_major()),
                join(&e.pose.t_mm.to_array()),
                float(e.time_s),
            ])
            .map_err(io_err)?;
    }
    let bytes = writer
        .into_inner()
        .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
    crate::io::write_atomic(path, &bytes)
}

/// Reads a results CSV. Every error names the file, the line, the column and what was
/// expected there. Blank lines are skipped.
pub fn read_results(path: &Path) -> Result<Vec<PoseEstimate>> {
    let bytes = crate::io::read_bytes(path)?;
    parse_results(&bytes, path)
}

/// Parses the content of a results CSV; `path` is only used in errors.
pub fn parse_results(bytes: &[u8], path: &Path) -> Result<Vec<PoseEstimate>> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes);
    let mut out = Vec::new();
    let mut header_seen = false;
    // Image -> (line, time) of its first estimate.
    let mut times: HashMap<(u32, u32), (u64, f64)> = HashMap::new();
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader.read_record(&mut record).map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            Error::format(
                path,
                format!("line {line}"),
                format!("not readable as CSV: {e}"),
            )
        })?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(|f| f.trim().is_empty()) {
            continue;
        }
        if !header_seen {
            let found: Vec<&str> = record.iter().map(str::trim).collect();
            if found != COLUMNS {
                return Err(Error::format(
                    path,
                    format!("line {line}"),
                    format!(
                        "expected the header `{RESULTS_HEADER}`, found `{}`; a BOP results \
                         file starts with this header",
                        found.join(",")
                    ),
                ));
            }
            header_seen = true;
            continue;
        }
        let estimate = parse_line(path, line, &record)?;
        let key = (estimate.scene_id, estimate.im_id);
        let (first_line, time) = *times.entry(key).or_insert((line, estimate.time_s));
        if time.to_bits() != estimate.time_s.to_bits() {
            return Err(Error::format(
                path,
                format!("line {line}, column 7 (time)"),
                format!(
                    "{} for scene {}, image {}, but line {first_line} has {time} for the same \
                     image; BOP requires one time per image",
                    estimate.time_s, key.0, key.1
                ),
            ));
        }
        out.push(estimate);
    }
    if !header_seen {
        return Err(Error::format(
            path,
            "line 1",
            format!("empty file; expected the header `{RESULTS_HEADER}`"),
        ));
    }
    Ok(out)
}

fn parse_line(path: &Path, line: u64, record: &csv::StringRecord) -> Result<PoseEstimate> {
    if record.len() != COLUMNS.len() {
        return Err(Error::format(
            path,
            format!("line {line}"),
            format!(
                "{} comma-separated columns; expected {} ({RESULTS_HEADER})",
                record.len(),
                COLUMNS.len()
            ),
        ));
    }
    let field = |col: usize| Field {
        path,
        line,
        col,
        text: record[col].trim(),
    };
    let r: [f64; 9] = field(4).floats()?;
    let t: [f64; 3] = field(5).floats()?;
    Ok(PoseEstimate {
        scene_id: field(0).id()?,
        im_id: field(1).id()?,
        obj_id: field(2).id()?,
        score: field(3).float()?,
        pose: Pose::from_row_major(r, t),
        time_s: field(6).float()?,
    })
}

/// One field of one line, for parsing with errors that say where it is.
struct Field<'a> {
    path: &'a Path,
    line: u64,
    /// 0-based column index.
    col: usize,
    text: &'a str,
}

impl Field<'_> {
    fn error(&self, expected: &str) -> Error {
        Error::format(
            self.path,
            format!(
                "line {}, column {} ({})",
                self.line,
                self.col + 1,
                COLUMNS[self.col]
            ),
            format!("expected {expected}, found `{}`", self.text),
        )
    }

    fn id(&self) -> Result<u32> {
        let digits = !self.text.is_empty() && self.text.bytes().all(|b| b.is_ascii_digit());
        digits
            .then(|| self.text.parse().ok())
            .flatten()
            .ok_or_else(|| self.error("a non-negative integer id"))
    }

    fn float(&self) -> Result<f64> {
        match self.text.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.error("a finite number")),
        }
    }

    fn floats<const N: usize>(&self) -> Result<[f64; N]> {
        let expected = format!("{N} space-separated finite numbers");
        let mut out = [0.0; N];
        let mut n = 0;
        for word in self.text.split_whitespace() {
            let v = match word.parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => return Err(self.error(&format!("{expected} (`{word}` is not one)"))),
            };
            if n < N {
                out[n] = v;
            }
            n += 1;
        }
        if n != N {
            return Err(self.error(&format!("{expected}, not {n}")));
        }
        Ok(out)
    }
}

/// A float in the shortest form that parses back to the same bits (`1.0`, `1e-7`).
fn float(v: f64) -> String {
    format!("{v:?}")
}

fn join(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| float(*v))
        .collect::<Vec<_>>()
        .join(" ")
}
