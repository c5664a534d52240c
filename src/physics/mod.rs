//! Physics shared by every model: written once, used by the 1-D models and
//! (later) the 2-D hexagonal-array model.

pub mod constitutive;
pub mod gas;
pub mod geometry;
pub mod oldroyd_b;
pub mod params;
pub mod rheometry;
pub mod spectrum;
