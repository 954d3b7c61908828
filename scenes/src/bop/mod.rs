//! BOP dataset I/O (filled by the BOP work).
