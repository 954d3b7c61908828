//! MATLAB level-5 `.mat` files as YCB-Video stores its per-frame `meta.mat`: numeric arrays
//! looked up by name, read with the `matfile` crate, with the shape and type quirks of the
//! dataset's files absorbed here so the reader asks for "a 3x4 stack" or "a vector".
//!
//! The quirks (see `shared/real/SOURCES.md`): MATLAB stores a double array in the smallest
//! integer type that holds its values (the real frames' `cls_indexes` and `factor_depth` are
//! doubles stored as uint8 / uint16), the synthetic frames use float32 and a 1xN row where the
//! real ones have an Nx1 column, and MATLAB drops trailing singleton dimensions, so a frame
//! with one object has 3x4 `poses` where others have 3x4xN. Every value is handed out as f64,
//! which holds every integer and float32 value exactly.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A parsed `.mat` file; errors name the file and the array.
#[derive(Debug, Clone)]
pub struct MatFile {
    path: PathBuf,
    inner: matfile::MatFile,
}

/// One numeric array: its dimensions and its values in MATLAB's column-major order (the
/// first index varies fastest), converted to f64.
#[derive(Debug, Clone, PartialEq)]
pub struct MatArray {
    pub dims: Vec<usize>,
    pub values: Vec<f64>,
}

impl MatFile {
    /// Reads and parses `path`. MATLAB v7.3 files (HDF5) are not level-5 files and are an
    /// error that says so.
    pub fn open(path: &Path) -> Result<MatFile> {
        let bytes = crate::io::read_bytes(path)?;
        let inner = matfile::MatFile::parse(bytes.as_slice()).map_err(|e| {
            let hint = if bytes.starts_with(b"MATLAB 7.3") {
                "; this is a MATLAB v7.3 (HDF5) file, re-save it with `save -v7` or scipy's savemat"
            } else {
                ""
            };
            Error::format(
                path,
                "MATLAB file",
                format!("not a readable MATLAB level-5 file ({e}){hint}"),
            )
        })?;
        Ok(MatFile {
            path: path.to_path_buf(),
            inner,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Whether a numeric array called `name` is present.
    pub fn has(&self, name: &str) -> bool {
        self.inner.find_by_name(name).is_some()
    }

    /// The numeric array `name`. `expected` says what the caller wants, for the message when
    /// it is missing (matfile skips cell, struct and char arrays, so those read as missing).
    pub fn array(&self, name: &str, expected: &str) -> Result<MatArray> {
        let Some(a) = self.inner.find_by_name(name) else {
            return Err(self.err(name, format!("missing; expected {expected}")));
        };
        let complex = || self.err(name, format!("complex values; expected {expected}"));
        use matfile::NumericData as N;
        fn widen<T: Copy + Into<f64>>(v: &[T]) -> Vec<f64> {
            v.iter().map(|&x| x.into()).collect()
        }
        // 64-bit integers have no lossless `Into<f64>`; the dataset never stores them, and
        // class ids or depth factors beyond 2^53 are not meaningful anyway.
        let values = match a.data() {
            N::Int8 { real, imag: None } => widen(real),
            N::UInt8 { real, imag: None } => widen(real),
            N::Int16 { real, imag: None } => widen(real),
            N::UInt16 { real, imag: None } => widen(real),
            N::Int32 { real, imag: None } => widen(real),
            N::UInt32 { real, imag: None } => widen(real),
            N::Int64 { real, imag: None } => real.iter().map(|&x| x as f64).collect(),
            N::UInt64 { real, imag: None } => real.iter().map(|&x| x as f64).collect(),
            N::Single { real, imag: None } => widen(real),
            N::Double { real, imag: None } => real.clone(),
            _ => return Err(complex()),
        };
        let dims = a.size().clone();
        if dims.iter().product::<usize>() != values.len() {
            return Err(self.err(
                name,
                format!(
                    "dimensions {dims:?} do not match its {} values",
                    values.len()
                ),
            ));
        }
        Ok(MatArray { dims, values })
    }

    /// A vector of any orientation (1xN, Nx1 or N): its values.
    pub fn vector(&self, name: &str) -> Result<Vec<f64>> {
        let a = self.array(name, "a vector")?;
        let non_singleton = a.dims.iter().filter(|&&d| d != 1).count();
        if non_singleton > 1 {
            return Err(self.err(
                name,
                format!("expected a vector (1xN or Nx1), found {:?}", a.dims),
            ));
        }
        Ok(a.values)
    }

    /// A single number (a 1x1 array).
    pub fn scalar(&self, name: &str) -> Result<f64> {
        let a = self.array(name, "a number (1x1)")?;
        match a.values.as_slice() {
            [v] => Ok(*v),
            _ => Err(self.err(name, format!("expected a number (1x1), found {:?}", a.dims))),
        }
    }

    /// A `rows x cols` matrix, as rows.
    pub fn matrix(&self, name: &str, rows: usize, cols: usize) -> Result<Vec<Vec<f64>>> {
        let a = self.array(name, &format!("a {rows}x{cols} matrix"))?;
        if a.dims != [rows, cols] {
            return Err(self.err(
                name,
                format!("expected a {rows}x{cols} matrix, found {:?}", a.dims),
            ));
        }
        Ok((0..rows)
            .map(|i| (0..cols).map(|j| a.values[i + rows * j]).collect())
            .collect())
    }

    /// A stack of `rows x cols` matrices (`rows x cols x N`, or `rows x cols` for N = 1 since
    /// MATLAB drops a trailing 1), each as rows.
    pub fn matrix_stack(&self, name: &str, rows: usize, cols: usize) -> Result<Vec<Vec<Vec<f64>>>> {
        let a = self.array(name, &format!("a {rows}x{cols}xN array"))?;
        let n = match a.dims.as_slice() {
            [r, c] if (*r, *c) == (rows, cols) => 1,
            [r, c, n] if (*r, *c) == (rows, cols) => *n,
            _ => {
                return Err(self.err(
                    name,
                    format!("expected a {rows}x{cols}xN array, found {:?}", a.dims),
                ));
            }
        };
        Ok((0..n)
            .map(|k| {
                (0..rows)
                    .map(|i| {
                        (0..cols)
                            .map(|j| a.values[i + rows * j + rows * cols * k])
                            .collect()
                    })
                    .collect()
            })
            .collect())
    }

    /// A content error at array `name` of this file.
    pub fn err(&self, name: &str, message: impl Into<String>) -> Error {
        Error::format(&self.path, format!("field \"{name}\""), message)
    }
}
