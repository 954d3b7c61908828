//! BOP `models_info.json`: per-object diameter, bounding box and symmetries, in millimetres.
//!
//! The file maps decimal object ids to objects with `diameter`, `min_x`, `min_y`, `min_z`,
//! `size_x`, `size_y`, `size_z` and optionally `symmetries_discrete` (row-major 4x4 matrices,
//! translation in mm) and `symmetries_continuous` (`{"axis": [3], "offset": [3 mm]}`).
//!
//! The writer reproduces bop_toolkit's `inout.save_json` layout byte for byte: one object per
//! line, `"id": {...}` with the object's keys sorted, `", "` and `": "` separators, Python's
//! float notation (`1.0`, `1e-05`), no newline after the closing brace. Ids are written in
//! numeric order. Every read error names the file, the object key and the field.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};

use crate::error::{Error, Result};
use crate::model::{ContinuousSymmetry, ModelInfo};
use crate::symmetry::{pose_from_bop_4x4, pose_to_bop_4x4};

/// How far a discrete symmetry's rotation may be from orthonormal: BOP rounds its matrices
/// to 6 significant digits, which leaves errors around 1e-5.
const ROTATION_TOLERANCE: f64 = 1e-3;

/// Reads a `models_info.json` file.
pub fn read_models_info(path: &Path) -> Result<BTreeMap<u32, ModelInfo>> {
    let text = crate::io::read_text(path)?;
    parse_models_info(&text, path)
}

/// Parses the text of a `models_info.json`; `path` names it in errors.
pub fn parse_models_info(text: &str, path: &Path) -> Result<BTreeMap<u32, ModelInfo>> {
    let doc: Value = serde_json::from_str(text).map_err(|e| Error::json(path, &e))?;
    let Value::Object(objects) = doc else {
        return Err(Error::format(
            path,
            "document",
            format!(
                "found {}; expected an object mapping object ids to model info",
                kind(&doc)
            ),
        ));
    };
    let mut out = BTreeMap::new();
    for (key, value) in &objects {
        let id = parse_id(key).ok_or_else(|| {
            Error::format(
                path,
                format!("object {key:?}"),
                "the key is not an object id; expected a decimal integer such as \"1\"",
            )
        })?;
        let place = Place { path, key };
        let info = parse_one(&place, value)?;
        if out.insert(id, info).is_some() {
            return Err(Error::format(
                path,
                format!("object {key:?}"),
                format!("object id {id} appears twice"),
            ));
        }
    }
    Ok(out)
}

/// Object ids are non-negative decimal integers; BOP writes them without leading zeros but
/// readers (Python's `int`) accept them, so do we.
fn parse_id(key: &str) -> Option<u32> {
    if key.is_empty() || !key.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    key.parse().ok()
}

/// The file and object a field belongs to, for error messages.
struct Place<'a> {
    path: &'a Path,
    key: &'a str,
}

impl Place<'_> {
    fn err(&self, field: &str, message: impl Into<String>) -> Error {
        Error::format(
            self.path,
            format!("object {:?}, field {field:?}", self.key),
            message,
        )
    }

    fn number(&self, obj: &Map<String, Value>, field: &str) -> Result<f64> {
        match obj.get(field) {
            None => Err(self.err(field, "missing; expected a number")),
            Some(v) => self.as_number(field, v),
        }
    }

    fn as_number(&self, field: &str, v: &Value) -> Result<f64> {
        v.as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| self.err(field, format!("found {}; expected a number", kind(v))))
    }

    fn numbers<const N: usize>(&self, field: &str, v: &Value) -> Result<[f64; N]> {
        let arr = v
            .as_array()
            .filter(|a| a.len() == N)
            .ok_or_else(|| self.err(field, format!("found {}; expected {N} numbers", kind(v))))?;
        let mut out = [0.0; N];
        for (i, x) in arr.iter().enumerate() {
            out[i] = self.as_number(&format!("{field}[{i}]"), x)?;
        }
        Ok(out)
    }

    /// An optional list; `None` when the field is absent.
    fn list<'v>(&self, obj: &'v Map<String, Value>, field: &str) -> Result<&'v [Value]> {
        match obj.get(field) {
            None => Ok(&[]),
            Some(Value::Array(a)) => Ok(a),
            Some(v) => Err(self.err(field, format!("found {}; expected a list", kind(v)))),
        }
    }
}

fn parse_one(place: &Place, value: &Value) -> Result<ModelInfo> {
    let Value::Object(obj) = value else {
        return Err(Error::format(
            place.path,
            format!("object {:?}", place.key),
            format!(
                "found {}; expected an object with the model info",
                kind(value)
            ),
        ));
    };
    let non_negative = |field: &str| -> Result<f64> {
        let x = place.number(obj, field)?;
        if x < 0.0 {
            return Err(place.err(field, format!("found {x}; expected a length >= 0")));
        }
        Ok(x)
    };
    let diameter_mm = non_negative("diameter")?;
    let min_mm = [
        place.number(obj, "min_x")?,
        place.number(obj, "min_y")?,
        place.number(obj, "min_z")?,
    ];
    let size_mm = [
        non_negative("size_x")?,
        non_negative("size_y")?,
        non_negative("size_z")?,
    ];

    let mut symmetries_discrete = Vec::new();
    for (i, v) in place.list(obj, "symmetries_discrete")?.iter().enumerate() {
        let field = format!("symmetries_discrete[{i}]");
        let m: [f64; 16] = place.numbers(&field, v)?;
        let pose = pose_from_bop_4x4(&m);
        let last_row_ok = [m[12], m[13], m[14], m[15] - 1.0]
            .iter()
            .all(|x| x.abs() <= ROTATION_TOLERANCE);
        if !last_row_ok
            || pose.orthonormality_error() > ROTATION_TOLERANCE
            || pose.r.determinant() <= 0.0
        {
            return Err(place.err(
                &field,
                "expected a rigid transform: a rotation (orthonormal, determinant +1) in the \
                 upper-left 3x3 and a last row of 0 0 0 1",
            ));
        }
        symmetries_discrete.push(pose);
    }

    let mut symmetries_continuous = Vec::new();
    for (i, v) in place.list(obj, "symmetries_continuous")?.iter().enumerate() {
        let field = format!("symmetries_continuous[{i}]");
        let Value::Object(sym) = v else {
            return Err(place.err(
                &field,
                format!(
                    "found {}; expected an object with \"axis\" and \"offset\"",
                    kind(v)
                ),
            ));
        };
        let get = |name: &str| {
            sym.get(name)
                .ok_or_else(|| place.err(&format!("{field}.{name}"), "missing; expected 3 numbers"))
        };
        let axis: [f64; 3] = place.numbers(&format!("{field}.axis"), get("axis")?)?;
        let offset_mm: [f64; 3] = place.numbers(&format!("{field}.offset"), get("offset")?)?;
        if axis.iter().all(|&a| a == 0.0) {
            return Err(place.err(
                &format!("{field}.axis"),
                "the axis is zero; expected a direction",
            ));
        }
        symmetries_continuous.push(ContinuousSymmetry { axis, offset_mm });
    }

    Ok(ModelInfo {
        diameter_mm,
        min_mm,
        size_mm,
        symmetries_discrete,
        symmetries_continuous,
    })
}

/// A JSON value's kind, for "found ..." in messages.
fn kind(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "a list",
        Value::Object(_) => "an object",
    }
}

/// One object as bop_toolkit writes it: fields in sorted key order (`json.dumps(...,
/// sort_keys=True)`), empty symmetry lists left out.
#[derive(Serialize)]
struct InfoOut<'a> {
    diameter: f64,
    min_x: f64,
    min_y: f64,
    min_z: f64,
    size_x: f64,
    size_y: f64,
    size_z: f64,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    symmetries_continuous: &'a [ContinuousOut],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    symmetries_discrete: &'a [[f64; 16]],
}

#[derive(Serialize)]
struct ContinuousOut {
    axis: [f64; 3],
    offset: [f64; 3],
}

/// The text of a `models_info.json` for `infos`, in bop_toolkit's layout. Non-finite values
/// are an error naming the object and field (JSON cannot hold them).
pub fn models_info_to_string(infos: &BTreeMap<u32, ModelInfo>) -> Result<String> {
    let mut out = String::from("{\n");
    for (n, (id, info)) in infos.iter().enumerate() {
        check_finite(*id, info)?;
        let continuous: Vec<ContinuousOut> = info
            .symmetries_continuous
            .iter()
            .map(|s| ContinuousOut {
                axis: s.axis,
                offset: s.offset_mm,
            })
            .collect();
        let discrete: Vec<[f64; 16]> = info
            .symmetries_discrete
            .iter()
            .map(pose_to_bop_4x4)
            .collect();
        let one = InfoOut {
            diameter: info.diameter_mm,
            min_x: info.min_mm[0],
            min_y: info.min_mm[1],
            min_z: info.min_mm[2],
            size_x: info.size_mm[0],
            size_y: info.size_mm[1],
            size_z: info.size_mm[2],
            symmetries_continuous: &continuous,
            symmetries_discrete: &discrete,
        };
        let mut buf = Vec::new();
        let mut ser = serde_json::Serializer::with_formatter(&mut buf, PythonFormatter);
        one.serialize(&mut ser)
            .map_err(|e| Error::Invalid(format!("models_info object {id}: {e}")))?;
        out.push_str(&format!("  \"{id}\": "));
        out.push_str(&String::from_utf8_lossy(&buf));
        if n + 1 != infos.len() {
            out.push(',');
        }
        out.push('\n');
    }
    out.push('}');
    Ok(out)
}

/// Writes `infos` to `path` atomically, in bop_toolkit's layout.
pub fn write_models_info(path: &Path, infos: &BTreeMap<u32, ModelInfo>) -> Result<()> {
    let text = models_info_to_string(infos)?;
    crate::io::write_atomic(path, text.as_bytes())
}

fn check_finite(id: u32, info: &ModelInfo) -> Result<()> {
    let bad = |field: &str| {
        Err(Error::Invalid(format!(
            "models_info object {id}, field {field:?}: not finite; JSON needs finite numbers"
        )))
    };
    if !info.diameter_mm.is_finite() {
        return bad("diameter");
    }
    for (k, axis) in ["x", "y", "z"].iter().enumerate() {
        if !info.min_mm[k].is_finite() {
            return bad(&format!("min_{axis}"));
        }
        if !info.size_mm[k].is_finite() {
            return bad(&format!("size_{axis}"));
        }
    }
    for (i, p) in info.symmetries_discrete.iter().enumerate() {
        if !pose_to_bop_4x4(p).iter().all(|x| x.is_finite()) {
            return bad(&format!("symmetries_discrete[{i}]"));
        }
    }
    for (i, s) in info.symmetries_continuous.iter().enumerate() {
        if !s.axis.iter().chain(&s.offset_mm).all(|x| x.is_finite()) {
            return bad(&format!("symmetries_continuous[{i}]"));
        }
    }
    Ok(())
}

/// serde_json output in the shape of Python's `json.dumps` defaults: `", "` and `": "`
/// separators and `repr(float)` numbers.
struct PythonFormatter;

impl serde_json::ser::Formatter for PythonFormatter {
    fn begin_array_value<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_key<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }

    fn write_f64<W: ?Sized + Write>(&mut self, w: &mut W, value: f64) -> std::io::Result<()> {
        w.write_all(python_float_repr(value).as_bytes())
    }
}

/// Python's `repr(float)` for a finite value: the shortest digits that round-trip,
/// positional when the decimal exponent is in `-4..16` (with `.0` for whole numbers),
/// otherwise `d.ddde+XX` with at least two exponent digits.
pub fn python_float_repr(x: f64) -> String {
    // Rust's `{:e}` gives the same shortest round-trip digits: "-1.2345e-7", "1e16", "0e0".
    let sci = format!("{x:e}");
    let (mantissa, exp) = sci.split_once('e').unwrap_or((&sci, "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let digits: String = mantissa.chars().filter(|c| *c != '.').collect();
    if !(-4..16).contains(&exp) {
        let (head, tail) = digits.split_at(1);
        let dot = if tail.is_empty() { "" } else { "." };
        let esign = if exp < 0 { '-' } else { '+' };
        return format!("{sign}{head}{dot}{tail}e{esign}{:02}", exp.abs());
    }
    let body = if exp < 0 {
        format!("0.{}{digits}", "0".repeat((-exp - 1) as usize))
    } else {
        let int_len = exp as usize + 1;
        if digits.len() <= int_len {
            format!("{digits}{}.0", "0".repeat(int_len - digits.len()))
        } else {
            format!("{}.{}", &digits[..int_len], &digits[int_len..])
        }
    };
    format!("{sign}{body}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn floats_print_like_python() {
        let cases = [
            (0.0, "0.0"),
            (-0.0, "-0.0"),
            (1.0, "1.0"),
            (102.099, "102.099"),
            (-0.00333777, "-0.00333777"),
            (0.0001, "0.0001"),
            (0.00001, "1e-05"),
            (1.5e-7, "1.5e-07"),
            (1e15, "1000000000000000.0"),
            (1e16, "1e+16"),
            (1.2345e20, "1.2345e+20"),
            (123456789.125, "123456789.125"),
            (0.1 + 0.2, "0.30000000000000004"),
            (1e-300, "1e-300"),
        ];
        for (x, want) in cases {
            assert_eq!(python_float_repr(x), want, "{x:?}");
        }
    }

    #[test]
    fn layout_matches_bop_toolkit() {
        let mut infos = BTreeMap::new();
        infos.insert(
            10,
            ModelInfo {
                diameter_mm: 164.628,
                min_mm: [-75.0923, -53.5375, -34.6207],
                size_mm: [150.185, 107.075, 69.2414],
                symmetries_discrete: vec![Pose::IDENTITY],
                symmetries_continuous: vec![ContinuousSymmetry {
                    axis: [0.0, 0.0, 1.0],
                    offset_mm: [0.0, 0.0, 0.0],
                }],
            },
        );
        infos.insert(2, ModelInfo::default());
        let text = models_info_to_string(&infos).unwrap();
        let want = "{\n  \"2\": {\"diameter\": 0.0, \"min_x\": 0.0, \"min_y\": 0.0, \"min_z\": 0.0, \
            \"size_x\": 0.0, \"size_y\": 0.0, \"size_z\": 0.0},\n  \"10\": {\"diameter\": 164.628, \
            \"min_x\": -75.0923, \"min_y\": -53.5375, \"min_z\": -34.6207, \"size_x\": 150.185, \
            \"size_y\": 107.075, \"size_z\": 69.2414, \"symmetries_continuous\": [{\"axis\": \
            [0.0, 0.0, 1.0], \"offset\": [0.0, 0.0, 0.0]}], \"symmetries_discrete\": [[1.0, 0.0, \
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]]}\n}";
        assert_eq!(text, want);
        assert_eq!(models_info_to_string(&BTreeMap::new()).unwrap(), "{\n}");
        infos.get_mut(&2).unwrap().size_mm[1] = f64::NAN;
        let e = models_info_to_string(&infos).unwrap_err().to_string();
        assert!(e.contains("object 2") && e.contains("size_y"), "{e}");
    }

    fn sample_infos() -> BTreeMap<u32, ModelInfo> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut infos = BTreeMap::new();
        for id in [1u32, 2, 10, 11, 100] {
            // Full-precision values: the round trip must hold to the last bit.
            let mut r = || rng.random_range(-300.0..300.0f64);
            let mut info = ModelInfo {
                diameter_mm: r().abs(),
                min_mm: [r(), r(), r()],
                size_mm: [r().abs(), r().abs(), r().abs() * 1e-9],
                ..Default::default()
            };
            if id == 10 {
                let q = crate::geometry::Quaternion::new(r(), r(), r(), r()).normalized();
                info.symmetries_discrete = vec![Pose::from_quaternion(
                    q,
                    glam::DVec3::new(r(), r(), r() * 1e20),
                )];
            }
            if id == 11 {
                info.symmetries_continuous = vec![ContinuousSymmetry {
                    axis: [r(), r(), r()],
                    offset_mm: [r(), 0.0, -0.0],
                }];
            }
            infos.insert(id, info);
        }
        infos
    }

    #[test]
    fn write_then_read_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("models/models_info.json");
        let infos = sample_infos();
        write_models_info(&path, &infos).unwrap();
        let back = read_models_info(&path).unwrap();
        assert_eq!(back, infos);
        // Ids in numeric order (a string sort would put "10" before "2").
        let text = std::fs::read_to_string(&path).unwrap();
        let pos = |k: &str| text.find(&format!("\"{k}\": {{")).unwrap();
        assert!(pos("1") < pos("2") && pos("2") < pos("10") && pos("10") < pos("100"));
    }

    fn parse_err(text: &str) -> String {
        parse_models_info(text, Path::new("models/models_info.json"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn bad_files_name_the_file_the_object_and_the_field() {
        let ok = r#""diameter": 1, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1, "size_y": 1, "size_z": 1"#;
        let e = parse_err(r#"{"1": {"diameter": 1,"#);
        assert!(
            e.contains("models_info.json") && e.contains("line 1"),
            "{e}"
        );
        let e = parse_err("[1, 2]");
        assert!(
            e.contains("models_info.json: document") && e.contains("found a list"),
            "{e}"
        );
        let e = parse_err(r#"{"5": {"diameter": "big"}}"#);
        assert_eq!(
            e,
            "models/models_info.json: object \"5\", field \"diameter\": found a string; expected a number"
        );
        let e = parse_err(
            r#"{"5": {"diameter": 3, "min_x": 0, "min_y": 0, "min_z": 0, "size_x": 1, "size_y": 1}}"#,
        );
        assert!(
            e.contains(r#"object "5", field "size_z": missing; expected a number"#),
            "{e}"
        );
        let e = parse_err(&format!(r#"{{"x7": {{{ok}}}}}"#));
        assert!(
            e.contains(r#"object "x7""#) && e.contains("object id"),
            "{e}"
        );
        let e = parse_err(&format!(
            r#"{{"3": {{{ok}, "symmetries_discrete": [[1, 0, 0]]}}}}"#
        ));
        assert!(
            e.contains(r#"field "symmetries_discrete[0]""#) && e.contains("16 numbers"),
            "{e}"
        );
        let m = "2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1";
        let e = parse_err(&format!(
            r#"{{"3": {{{ok}, "symmetries_discrete": [[{m}]]}}}}"#
        ));
        assert!(
            e.contains("symmetries_discrete[0]") && e.contains("rigid"),
            "{e}"
        );
        let e = parse_err(&format!(
            r#"{{"3": {{{ok}, "symmetries_continuous": [{{"axis": [0, 0, 1]}}]}}}}"#
        ));
        assert!(
            e.contains(r#"field "symmetries_continuous[0].offset": missing"#),
            "{e}"
        );
        let e = parse_err(&format!(
            r#"{{"3": {{{ok}, "symmetries_continuous": [{{"axis": [0, 0, 0], "offset": [0, 0, 0]}}]}}}}"#
        ));
        assert!(
            e.contains("symmetries_continuous[0].axis") && e.contains("zero"),
            "{e}"
        );
        let e = parse_err(&format!(r#"{{"3": {{{ok}, "diameter": -1}}}}"#));
        assert!(e.contains(r#"field "diameter""#), "{e}");
        let e = parse_err(&format!(r#"{{"3": {{{ok}}}, "03": {{{ok}}}}}"#));
        assert!(e.contains("twice"), "{e}");
        assert!(parse_models_info(&format!(r#"{{"3": {{{ok}}}}}"#), Path::new("m")).is_ok());
    }
}
