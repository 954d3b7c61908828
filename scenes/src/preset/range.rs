//! `[min, max]` ranges in presets.
//!
//! A preset writes a range as `[min, max]`, as `{ min = .., max = .. }`, or as a single number
//! meaning `min = max`. It is always written back as `[min, max]`. Whether a range is ordered
//! and within bounds is checked by validation, not here, so that the error can name the field.

use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, Deserialize, Deserializer, IntoDeserializer, MapAccess, SeqAccess, Visitor};
use serde::ser::{Serialize, SerializeTuple, Serializer};

/// A closed interval `[min, max]` sampled uniformly by the renderer; `min == max` is a fixed
/// value. The unit is the one its field name says (`_mm`, `_deg`, `_px`, ...).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range<T> {
    pub min: T,
    pub max: T,
}

impl<T: Copy> Range<T> {
    /// The range `[min, max]`.
    pub const fn new(min: T, max: T) -> Self {
        Range { min, max }
    }

    /// The range holding only `value`.
    pub const fn fixed(value: T) -> Self {
        Range {
            min: value,
            max: value,
        }
    }
}

impl<T: Serialize> Serialize for Range<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(2)?;
        t.serialize_element(&self.min)?;
        t.serialize_element(&self.max)?;
        t.end()
    }
}

impl<'de, T: Deserialize<'de> + Copy> Deserialize<'de> for Range<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_any(RangeVisitor(PhantomData))
    }
}

struct RangeVisitor<T>(PhantomData<T>);

impl<T> RangeVisitor<T> {
    fn scalar<'de, E: de::Error, V: IntoDeserializer<'de, E>>(v: V) -> Result<Range<T>, E>
    where
        T: Deserialize<'de> + Copy,
    {
        let x = T::deserialize(v.into_deserializer())?;
        Ok(Range::fixed(x))
    }
}

impl<'de, T: Deserialize<'de> + Copy> Visitor<'de> for RangeVisitor<T> {
    type Value = Range<T>;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str("a range: `[min, max]`, `{ min = .., max = .. }` or a single number")
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        Self::scalar(v)
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        Self::scalar(v)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        Self::scalar(v)
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let min = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(0, &"2 elements `[min, max]`"))?;
        let max = seq
            .next_element()?
            .ok_or_else(|| de::Error::invalid_length(1, &"2 elements `[min, max]`"))?;
        if seq.next_element::<de::IgnoredAny>()?.is_some() {
            return Err(de::Error::invalid_length(3, &"2 elements `[min, max]`"));
        }
        Ok(Range { min, max })
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let (mut min, mut max) = (None, None);
        while let Some(key) = map.next_key::<String>()? {
            let slot = match key.as_str() {
                "min" => &mut min,
                "max" => &mut max,
                other => return Err(de::Error::unknown_field(other, &["min", "max"])),
            };
            if slot.is_some() {
                return Err(de::Error::custom(format!("duplicate field `{key}`")));
            }
            *slot = Some(map.next_value()?);
        }
        Ok(Range {
            min: min.ok_or_else(|| de::Error::missing_field("min"))?,
            max: max.ok_or_else(|| de::Error::missing_field("max"))?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize, serde::Serialize)]
    struct W {
        r: Range<f64>,
        n: Range<u32>,
    }

    #[test]
    fn accepts_three_spellings_and_writes_an_array() {
        let w: W = toml::from_str("r = [1, 2.5]\nn = { max = 4, min = 2 }").unwrap();
        assert_eq!(w.r, Range::new(1.0, 2.5));
        assert_eq!(w.n, Range::new(2, 4));
        let w: W = toml::from_str("r = 3.5\nn = 7").unwrap();
        assert_eq!((w.r, w.n), (Range::fixed(3.5), Range::fixed(7)));
        let text = toml::to_string(&w).unwrap();
        assert!(text.contains("r = [3.5, 3.5]"), "{text}");
        assert!(text.contains("n = [7, 7]"), "{text}");
    }

    #[test]
    fn rejects_wrong_shapes() {
        for bad in [
            "r = [1]\nn = 1",
            "r = [1, 2, 3]\nn = 1",
            "r = { min = 1 }\nn = 1",
            "r = { min = 1, max = 2, mid = 3 }\nn = 1",
            "r = \"wide\"\nn = 1",
            "r = 1\nn = -2",
            "r = 1\nn = 2.5",
        ] {
            assert!(toml::from_str::<W>(bad).is_err(), "accepted {bad:?}");
        }
    }
}
