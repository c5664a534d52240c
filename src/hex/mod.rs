//! The full 2-D simulation of §3: a bidisperse hexagonal array of bubbles growing by gas
//! diffusion in an Oldroyd-B fluid, on a mesh that moves with the fluid.
//!
//! * [`transfer`] — moving fields between meshes on a remesh (A kept SPD, gas conserved).
pub mod transfer;
