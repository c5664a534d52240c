//! The 2-D finite-element core: small pieces, each usable alone.
//!
//! * [`domain`] — fluid domains as loops of straight and circular sides with boundary kinds.
//! * [`mesh`] — six-node (quadratic) triangle meshes with tagged boundary edges.
//! * [`mesher`] — meshing a domain with spade's constrained Delaunay refinement and a size field.
//! * [`quality`] — element quality: angles, aspect ratios, Jacobians of curved elements.
//! * [`linsolve`] — sparse direct solves with faer, symbolic factorisations reused.
pub mod domain;
pub mod linsolve;
pub mod mesh;
pub mod mesher;
pub mod quality;
