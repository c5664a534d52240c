//! The 2-D finite-element core: small pieces, each usable alone.
//!
//! * [`domain`] — fluid domains as loops of straight, circular and piecewise-quadratic sides with boundary kinds.
//! * [`mesh`] — six-node (quadratic) triangle meshes with tagged boundary edges.
//! * [`mesher`] — meshing a domain with spade's constrained Delaunay refinement and a size field.
//! * [`torus_mesh`] — six-node meshes of a doubly periodic cell with holes (circles or closed P2 curves) (the torus of a 2-D foam).
//! * [`film`] — the local fluid thickness t(x) of a symmetry cell or a periodic foam, the size field's input.
//! * [`torus_remesh`] — remeshing a moved mesh of the torus with the foam's film-thickness size field, bubble areas kept.
//! * [`remesh`] — the current domain of a moved mesh, a film-thickness size field, remeshing and when to.
//! * [`quality`] — element quality: angles, aspect ratios, Jacobians of curved elements.
//! * [`quadrature`] — rules on the reference triangle and interval.
//! * [`basis`] — P1 and P2 Lagrange bases and the isoparametric map.
//! * [`locate`] — point location in six-node meshes (bucket grid, inverse isoparametric map), planar and on the torus.
//! * [`measures`] — areas, arc lengths, their rates, integrals of fields on the curved geometry.
//! * [`jet`] — second-order automatic differentiation for manufactured solutions.
//! * [`linsolve`] — sparse direct solves with faer, symbolic factorisations reused.
//! * [`sparse`] — sparsity patterns built once per mesh, assembly that refills values.
//! * [`dofs`] — velocity unknowns with mirror constraints and the expansion mode.
//! * [`stokes`] — Taylor–Hood Stokes flow with slip, traction and the expansion unknown (eqs 12, 16, 22).
//! * [`periodic_stokes`] — Taylor–Hood Stokes in a periodic cell, velocity periodic up to a macroscopic gradient G (prescribed or free expansion), surface tension, a kept factorisation and pressure responses.
//! * [`diffusion`] — implicit, conservative gas diffusion coupled to the bubbles (eqs 14, 17–19), on the symmetry cell or the torus.
//! * [`transfer`] — fields from an old mesh to a new one on a remesh (gas kept exactly, A SPD with its peaks), on the symmetry cell or the torus.
//! * [`crosscheck`] — problems exported for an independent solution with scikit-fem.
pub mod basis;
pub mod crosscheck;
pub mod diffusion;
pub mod dofs;
pub mod domain;
pub mod film;
pub mod jet;
pub mod linsolve;
pub mod locate;
pub mod measures;
pub mod mesh;
pub mod mesher;
pub mod periodic_stokes;
pub mod quadrature;
pub mod quality;
pub mod remesh;
pub mod sparse;
pub mod stokes;
pub mod torus_mesh;
pub mod torus_remesh;
pub mod transfer;
