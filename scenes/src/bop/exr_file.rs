//! What the EXR files pam writes and reads share: one layer of f32 channels written
//! deterministically and atomically, and a layer size checked before any pixel is read.

use std::path::Path;

use exr::prelude::*;

use crate::error::{Error, Result};

/// Writes one layer named `name` of `size` holding `channels`, atomically. Blocks go in
/// increasing order: the parallel compressor's default order is whichever block finishes
/// first, and the same image must give the same bytes.
pub fn write_layer(
    path: &Path,
    size: (usize, usize),
    name: &str,
    channels: Vec<AnyChannel<FlatSamples>>,
) -> Result<()> {
    let layer = Layer::new(
        size,
        LayerAttributes::named(name),
        Encoding {
            line_order: LineOrder::Increasing,
            ..Encoding::FAST_LOSSLESS
        },
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut bytes = Vec::new();
    Image::from_layer(layer)
        .write()
        .to_buffered(std::io::Cursor::new(&mut bytes))
        .map_err(|e| Error::format(path, "EXR encoding", e.to_string()))?;
    crate::io::write_atomic(path, &bytes)
}

/// The size of the first layer of the EXR at `path`, from its header alone; sides of 0 or
/// above `max_side` are an error naming the file.
pub fn layer_size(path: &Path, max_side: usize) -> Result<(usize, usize)> {
    let meta = exr::meta::MetaData::read_from_file(path, false)
        .map_err(|e| Error::format(path, "EXR header", e.to_string()))?;
    let header = meta
        .headers
        .first()
        .ok_or_else(|| Error::format(path, "EXR header", "no layer; expected one"))?;
    let (w, h) = (header.layer_size.x(), header.layer_size.y());
    if w == 0 || h == 0 || w > max_side || h > max_side {
        return Err(Error::format(
            path,
            "EXR layer size",
            format!("{w}x{h}; expected sides of 1 to {max_side} pixels"),
        ));
    }
    Ok((w, h))
}
