//! The full 2-D simulation of §3: a bidisperse hexagonal array of bubbles growing by gas
//! diffusion in an Oldroyd-B fluid (or any model and spectrum of `physics::constitutive`), on a mesh that moves with the fluid.
//!
//! * [`case`] — the input: cell, fluid, mesh and step settings, validation and size estimate.
//! * [`checkpoint`] — the sealed checkpoint of a run and its verification before a resume.
//! * [`early`] — the t = 0⁺ flow: initial growth rates against the `circles` model.
//! * [`polymer`] — the constitutive model and its modes at the material points (stress,
//!   rate, Jacobian, SPD fallback, from `physics::constitutive`).
//! * [`run`] — a case run to its end: adaptive steps, invariants, samples, remeshing,
//!   checkpoints; one loop for both cells.
//! * [`run_cell`] — what the loop needs of a cell beyond the step's: initial mesh and
//!   state, remesh, snapshot, checkpoint mesh record.
//! * [`state`] — what evolves (nodes, A on material points, c, π) and the diagnostics.
//! * [`step`] — one time step: a linearly implicit W-method of orders 3 and 2 (the bubbles'
//!   pressure–volume coupling and the relaxation of A implicit).
//! * [`transfer`] — moving fields between meshes on a remesh (A kept SPD and its peaks, gas conserved).
pub mod case;
pub mod cell;
pub mod checkpoint;
pub mod early;
pub mod periodic_cell;
pub mod polymer;
pub mod run;
pub mod run_cell;
pub mod state;
pub mod step;
pub mod transfer;
