//! Catalogue (filled by the catalogue work).
