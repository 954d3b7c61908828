//! The items of an epoch: every (frame, instance) of a source whose object the run trains on,
//! less the instances known up front to have too few pixels with depth.

use super::objects::ObjectTable;
use super::source::FrameSource;
use crate::error::Result;

/// One training item: instance `instance` (index into [`scenes::AnnotatedFrame::objects`])
/// of frame `frame` of the source.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Item {
    pub frame: usize,
    pub instance: usize,
}

/// The items of a source, in frame then instance order, with what was left out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ItemIndex {
    pub items: Vec<Item>,
    /// Instances of objects the run does not train on.
    pub other_objects: usize,
    /// Instances whose annotations say they have at most `min_valid_depth_px` visible pixels
    /// with depth (they could never make a sample).
    pub too_few_pixels: usize,
}

impl ItemIndex {
    /// Lists the items of `source` for `objects`, reading annotations only (through
    /// [`FrameSource::instances`]). An instance is dropped when its object is not in the
    /// table or when its known bound on visible pixels with depth is `<= min_valid_depth_px`;
    /// instances without a known bound are kept and checked when sampled.
    pub fn build(
        source: &dyn FrameSource,
        objects: &ObjectTable,
        min_valid_depth_px: usize,
    ) -> Result<ItemIndex> {
        let mut index = ItemIndex {
            items: Vec::new(),
            other_objects: 0,
            too_few_pixels: 0,
        };
        for frame in 0..source.len() {
            for (instance, info) in source.instances(frame)?.into_iter().enumerate() {
                if !objects.contains(info.obj_id) {
                    index.other_objects += 1;
                } else if info
                    .max_valid_depth_px
                    .is_some_and(|n| n <= min_valid_depth_px as u64)
                {
                    index.too_few_pixels += 1;
                } else {
                    index.items.push(Item { frame, instance });
                }
            }
        }
        Ok(index)
    }

    pub fn len(&self) -> usize {
        self.items.len()
    }

    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
}
