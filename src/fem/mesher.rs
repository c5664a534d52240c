//! Meshing (in progress).
