//! Scene presets (filled by the preset work).
