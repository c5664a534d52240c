//! One bubble and its fluid in radial symmetry.
use serde::{Deserialize, Serialize};

/// Space dimension of a radial cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dimension {
    /// Circular bubble (2-D), size = area.
    Circle,
    /// Spherical bubble (3-D), size = R³.
    Sphere,
}
