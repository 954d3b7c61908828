//! Reading `models_info.json`: parsing and checking every object's fields, with errors that
//! name the file, the object and the field.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{Map, Value};

use crate::error::{Error, Result};
use crate::model::{ContinuousSymmetry, ModelInfo};
use crate::symmetry::pose_from_bop_4x4;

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

#[cfg(test)]
mod tests {
    use super::*;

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
