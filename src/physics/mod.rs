//! Physics shared by every model: written once, used by the 1-D models, the 2-D
//! hexagonal-array model and the foam to come (`packing`: its initial bubbles).

pub mod constitutive;
pub mod gas;
pub mod geometry;
pub mod oldroyd_b;
pub mod packing;
pub mod params;
pub mod rheometry;
pub mod spectrum;
