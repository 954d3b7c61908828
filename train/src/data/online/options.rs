//! How an [`OnlineRenderSource`](super::OnlineRenderSource) makes its frames
//! ([`OnlineOptions`]) and what it has made so far ([`OnlineStats`]).

/// How an [`OnlineRenderSource`](super::OnlineRenderSource) makes its frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    /// The render seed (pam-render's `--seed`): scenes and views derive from it.
    pub seed: u64,
    /// Frames of the virtual dataset (`len()`); scenes are `ceil(frames / views)`.
    pub frames: usize,
    /// Image size relative to the preset's (1.0: as the preset renders; 0.25: a quarter of
    /// each side, for CPU runs): the preset's camera scaled, as its `render.image_size_px`.
    pub scale: f64,
    /// Composed scenes kept (each holds its surfaces' meshes and textures).
    pub cached_scenes: usize,
    /// Rendered frames kept.
    pub cached_frames: usize,
    /// Threads composing scenes (at least 1).
    pub compose_threads: usize,
}

impl Default for OnlineOptions {
    fn default() -> Self {
        OnlineOptions {
            seed: 0,
            frames: 10_000,
            scale: 1.0,
            cached_scenes: 4,
            cached_frames: 8,
            compose_threads: 1,
        }
    }
}

/// What a source has made so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OnlineStats {
    pub scenes_composed: u64,
    pub frames_rendered: u64,
}
