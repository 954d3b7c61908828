//! The JSON layout of bop_toolkit's `inout.save_json`, and checked field access for reading.
//!
//! Writing: a top-level object is written as `{`, then one line per key (`  "KEY": VALUE`,
//! comma-separated, keys in numeric order for image ids), then `}` with no trailing newline.
//! Each value is Python's `json.dumps(v, sort_keys=True)`: `", "` between items, `": "` after
//! keys, keys sorted. Our entry structs declare their fields in sorted order, so serde emits
//! them sorted. Floats use serde_json's shortest round-trip form (ryu), the same digits as
//! Python's `repr`; only the exponent spelling differs (`1e-7` vs `1e-07`), which every JSON
//! reader accepts.
//!
//! Reading: any valid JSON layout is accepted. Values are walked by hand (not derived) so an
//! error can say `image "3", entry 2, field "cam_t_m2c": expected 3 numbers, found 2`.

use std::io;
use std::path::Path;

use serde::Serialize;
use serde_json::{Map, Value};

use crate::error::{Error, Result};

/// Python's `json.dumps` separators. NaN and infinity would become `null` in serde_json; the
/// BOP structs have no optional-null values, so a `null` can only be a non-finite float and
/// is refused rather than written.
struct PythonFormatter;

impl serde_json::ser::Formatter for PythonFormatter {
    fn write_null<W: ?Sized + io::Write>(&mut self, _: &mut W) -> io::Result<()> {
        Err(io::Error::other(
            "a non-finite number (NaN or infinity) cannot be written",
        ))
    }

    fn begin_array_value<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_key<W: ?Sized + io::Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> io::Result<()> {
        if first { Ok(()) } else { w.write_all(b", ") }
    }

    fn begin_object_value<W: ?Sized + io::Write>(&mut self, w: &mut W) -> io::Result<()> {
        w.write_all(b": ")
    }
}

/// `value` as Python's `json.dumps(value, sort_keys=True)` would write it (given sorted fields).
pub(crate) fn dumps(value: &impl Serialize) -> std::result::Result<String, serde_json::Error> {
    let mut out = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut out, PythonFormatter);
    value.serialize(&mut ser)?;
    // serde_json writes only UTF-8.
    Ok(String::from_utf8(out).unwrap_or_default())
}

/// One line of a top-level object: `  "KEY": VALUE` (no comma, no newline).
pub(crate) fn entry_line(file: &Path, key: &str, value: &impl Serialize) -> Result<String> {
    let json = dumps(value).map_err(|e| {
        Error::format(
            file,
            format!("image \"{key}\""),
            format!("cannot write entry: {e}"),
        )
    })?;
    Ok(format!("  \"{key}\": {json}"))
}

/// A whole per-scene file (`scene_camera`, `scene_gt`, `scene_gt_info`): one line per image,
/// in image-id order, made by `line`.
pub(crate) fn scene_file<T>(
    entries: &std::collections::BTreeMap<u32, T>,
    line: impl Fn(u32, &T) -> Result<String>,
) -> Result<String> {
    let lines = entries
        .iter()
        .map(|(id, e)| line(*id, e))
        .collect::<Result<Vec<_>>>()?;
    Ok(layout(&lines))
}

/// Joins entry lines into the whole file, exactly as `save_json` lays out a dict.
pub(crate) fn layout<'a>(lines: impl IntoIterator<Item = &'a String>) -> String {
    let mut out = String::from("{\n");
    let mut first = true;
    for line in lines {
        if !first {
            out.push_str(",\n");
        }
        out.push_str(line);
        first = false;
    }
    if !first {
        out.push('\n');
    }
    out.push('}');
    out
}

/// Parses `path` as a JSON object, with line and column in a syntax error.
pub(crate) fn read_object(path: &Path) -> Result<Map<String, Value>> {
    match crate::io::read_json::<Value>(path)? {
        Value::Object(m) => Ok(m),
        other => Err(Error::format(
            path,
            "top level",
            format!("expected a JSON object, found {}", kind(&other)),
        )),
    }
}

/// Parses a file keyed by image ids (`scene_*.json`): the keys as numbers, in numeric order.
pub(crate) fn read_image_map(path: &Path) -> Result<Vec<(u32, String, Value)>> {
    let map = read_object(path)?;
    let mut out = Vec::with_capacity(map.len());
    for (key, value) in map {
        let id = parse_id(&key).ok_or_else(|| {
            Error::format(
                path,
                format!("image \"{key}\""),
                "expected a non-negative decimal image id as the key",
            )
        })?;
        out.push((id, key, value));
    }
    out.sort_by_key(|(id, _, _)| *id);
    if let Some(w) = out.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::format(
            path,
            format!("image \"{}\"", w[1].1),
            format!("image id {} appears twice (also as \"{}\")", w[1].0, w[0].1),
        ));
    }
    Ok(out)
}

fn parse_id(key: &str) -> Option<u32> {
    if key.is_empty() || !key.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    key.parse().ok()
}

/// A short description of a JSON value's type, for "expected X, found Y".
pub(crate) fn kind(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("{b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!("the string {s:?}"),
        Value::Array(a) => format!("a list of {} items", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

/// Where a value sits in a file, for error messages.
#[derive(Clone, Copy)]
pub(crate) struct Place<'a> {
    pub file: &'a Path,
    /// The image key as written in the file.
    pub image: Option<&'a str>,
    /// The index in that image's list (the BOP `gt_id`), where the file has lists.
    pub entry: Option<usize>,
}

impl<'a> Place<'a> {
    pub fn file(file: &'a Path) -> Self {
        Place {
            file,
            image: None,
            entry: None,
        }
    }

    pub fn image(file: &'a Path, image: &'a str) -> Self {
        Place {
            file,
            image: Some(image),
            entry: None,
        }
    }

    pub fn entry(self, entry: usize) -> Self {
        Place {
            entry: Some(entry),
            ..self
        }
    }

    fn describe(&self, field: Option<&str>) -> String {
        let mut parts = Vec::new();
        if let Some(i) = self.image {
            parts.push(format!("image \"{i}\""));
        }
        if let Some(e) = self.entry {
            parts.push(format!("entry {e}"));
        }
        if let Some(f) = field {
            parts.push(format!("field \"{f}\""));
        }
        if parts.is_empty() {
            "top level".into()
        } else {
            parts.join(", ")
        }
    }

    pub fn error(&self, field: Option<&str>, message: impl Into<String>) -> Error {
        Error::format(self.file, self.describe(field), message)
    }

    /// The value as an object.
    pub fn object<'v>(&self, v: &'v Value) -> Result<&'v Map<String, Value>> {
        v.as_object()
            .ok_or_else(|| self.error(None, format!("expected an object, found {}", kind(v))))
    }

    /// The value as a list.
    pub fn list<'v>(&self, v: &'v Value) -> Result<&'v Vec<Value>> {
        v.as_array()
            .ok_or_else(|| self.error(None, format!("expected a list, found {}", kind(v))))
    }

    /// A field that must be present.
    pub fn get<'v>(&self, obj: &'v Map<String, Value>, field: &str) -> Result<&'v Value> {
        obj.get(field)
            .ok_or_else(|| self.error(Some(field), "missing (a required field)"))
    }

    pub fn f64(&self, obj: &Map<String, Value>, field: &str) -> Result<f64> {
        let v = self.get(obj, field)?;
        v.as_f64()
            .ok_or_else(|| self.error(Some(field), format!("expected a number, found {}", kind(v))))
    }

    pub fn u32(&self, obj: &Map<String, Value>, field: &str) -> Result<u32> {
        let v = self.get(obj, field)?;
        v.as_u64()
            .and_then(|n| u32::try_from(n).ok())
            .ok_or_else(|| {
                self.error(
                    Some(field),
                    format!(
                        "expected a non-negative integer below 2^32, found {}",
                        kind(v)
                    ),
                )
            })
    }

    pub fn i64(&self, obj: &Map<String, Value>, field: &str) -> Result<i64> {
        let v = self.get(obj, field)?;
        v.as_i64().ok_or_else(|| {
            self.error(
                Some(field),
                format!("expected an integer, found {}", kind(v)),
            )
        })
    }

    /// A list of exactly `N` numbers.
    pub fn f64s<const N: usize>(&self, obj: &Map<String, Value>, field: &str) -> Result<[f64; N]> {
        let v = self.get(obj, field)?;
        let items = self.exact_list::<N>(v, field, "numbers")?;
        let mut out = [0.0; N];
        for (i, item) in items.iter().enumerate() {
            out[i] = item.as_f64().ok_or_else(|| {
                self.error(
                    Some(field),
                    format!("item {i}: expected a number, found {}", kind(item)),
                )
            })?;
        }
        Ok(out)
    }

    /// A list of exactly `N` integers that fit in `i32`.
    pub fn i32s<const N: usize>(&self, obj: &Map<String, Value>, field: &str) -> Result<[i32; N]> {
        let v = self.get(obj, field)?;
        let items = self.exact_list::<N>(v, field, "integers")?;
        let mut out = [0; N];
        for (i, item) in items.iter().enumerate() {
            out[i] = item
                .as_i64()
                .and_then(|n| i32::try_from(n).ok())
                .ok_or_else(|| {
                    self.error(
                        Some(field),
                        format!("item {i}: expected an integer, found {}", kind(item)),
                    )
                })?;
        }
        Ok(out)
    }

    fn exact_list<'v, const N: usize>(
        &self,
        v: &'v Value,
        field: &str,
        what: &str,
    ) -> Result<&'v Vec<Value>> {
        let items = v.as_array().ok_or_else(|| {
            self.error(
                Some(field),
                format!("expected a list of {N} {what}, found {}", kind(v)),
            )
        })?;
        if items.len() != N {
            return Err(self.error(
                Some(field),
                format!("expected {N} {what}, found {}", items.len()),
            ));
        }
        Ok(items)
    }
}

/// Fails with the field name if any value is NaN or infinite (JSON cannot hold them).
pub(crate) fn check_finite(what: &str, field: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(Error::Invalid(format!(
            "{what}: field \"{field}\" item {i} is {}, which JSON cannot store",
            values[i]
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dumps_matches_python_separators_and_float_repr() {
        #[derive(Serialize)]
        struct E {
            a: [f64; 3],
            b: u32,
        }
        let s = dumps(&E {
            a: [0.0, 1.0, -0.1],
            b: 7,
        })
        .unwrap();
        assert_eq!(s, r#"{"a": [0.0, 1.0, -0.1], "b": 7}"#);
        assert!(dumps(&[f64::NAN]).is_err());
    }

    #[test]
    fn layout_is_one_line_per_entry() {
        let lines = vec!["  \"0\": 1".to_string(), "  \"10\": 2".to_string()];
        assert_eq!(layout(&lines), "{\n  \"0\": 1,\n  \"10\": 2\n}");
        assert_eq!(layout(&Vec::new()), "{\n}");
    }

    #[test]
    fn ids_must_be_decimal() {
        assert_eq!(parse_id("0012"), Some(12));
        assert_eq!(parse_id("-1"), None);
        assert_eq!(parse_id("1e3"), None);
        assert_eq!(parse_id(""), None);
        assert_eq!(parse_id("99999999999"), None);
    }
}
