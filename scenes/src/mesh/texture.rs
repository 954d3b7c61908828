//! placeholder, filled by the mesh-loader work
