//! Built-in procedural objects (filled by the procedural work).
