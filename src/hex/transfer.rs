//! Field transfer between meshes (in progress).
