//! Computational domains as closed loops of straight and circular sides.
//!
//! A [`Domain`] is the fluid region: one counter-clockwise loop of [`Side`]s, each a
//! [`Curve`] (a segment or a circular arc) with a [`SideKind`] saying which boundary
//! condition holds on it. The constructors build the domains of the paper:
//!
//! * [`Domain::hex_cell`] — the bidisperse unit cell of Fig. 1 (SPEC §3): the
//!   30°–60°–90° triangle O1–O2–A minus 1/12 of bubble 1 (centre O1) and 1/6 of
//!   bubble 2 (centre O2). O1 is the origin, O2 = (d, 0), A = (3d/4, d√3/4). The loop
//!   runs D → C (mirror, on O1O2) → arc C → B (bubble 2) → B → A (mirror, on O2A) →
//!   A → E (mirror, on O1A) → arc E → D (bubble 1).
//! * [`Domain::monodisperse_cell`] — the cell of ref. \[5\], one third of the triangle:
//!   O (bubble, 30°), M = (d/2, 0) (90°), T = (d/2, d/(2√3)) (60°).
//! * [`Domain::annular_sector`] — a bubble in a wedge of an annulus with a free
//!   (ambient-traction) outer arc: the radially symmetric problem of the 1-D `circles`
//!   model, used to verify the 2-D solver against it.
//!
//! The lattice expands homogeneously about the origin (SPEC §4), so every mirror line
//! `n·x = h` moves with normal speed `ε h`; the lines through the origin (h = 0) stay put.

use crate::physics::geometry::HexCell;
use std::f64::consts::PI;

/// A point of the plane.
pub type Point = [f64; 2];

/// The geometry of one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Curve {
    /// The segment from `from` to `to`.
    Line {
        /// Start point.
        from: Point,
        /// End point.
        to: Point,
    },
    /// The circular arc of `radius` about `centre` from angle `from` to angle `to`
    /// (radians; counter-clockwise if `to > from`, clockwise otherwise).
    Arc {
        /// Centre of the circle.
        centre: Point,
        /// Radius.
        radius: f64,
        /// Start angle.
        from: f64,
        /// End angle.
        to: f64,
    },
}

impl Curve {
    /// The point at parameter `s ∈ [0, 1]` (uniform in arc length).
    pub fn point(&self, s: f64) -> Point {
        match *self {
            Curve::Line { from, to } => [from[0] + s * (to[0] - from[0]), from[1] + s * (to[1] - from[1])],
            Curve::Arc {
                centre,
                radius,
                from,
                to,
            } => {
                let t = from + s * (to - from);
                [centre[0] + radius * t.cos(), centre[1] + radius * t.sin()]
            }
        }
    }

    /// Length of the side.
    pub fn length(&self) -> f64 {
        match *self {
            Curve::Line { from, to } => (to[0] - from[0]).hypot(to[1] - from[1]),
            Curve::Arc { radius, from, to, .. } => radius * (to - from).abs(),
        }
    }

    /// Start point.
    pub fn start(&self) -> Point {
        self.point(0.0)
    }

    /// End point.
    pub fn end(&self) -> Point {
        self.point(1.0)
    }

    /// The parameter `s ∈ [0, 1]` of the point of the side nearest to `p`, and that point.
    pub fn project(&self, p: Point) -> (f64, Point) {
        let s = match *self {
            Curve::Line { from, to } => {
                let d = [to[0] - from[0], to[1] - from[1]];
                let l2 = d[0] * d[0] + d[1] * d[1];
                (((p[0] - from[0]) * d[0] + (p[1] - from[1]) * d[1]) / l2).clamp(0.0, 1.0)
            }
            Curve::Arc { centre, from, to, .. } => {
                let t = (p[1] - centre[1]).atan2(p[0] - centre[0]);
                // Bring t into the arc's angular range, then clamp.
                let mid = 0.5 * (from + to);
                let t = t + (2.0 * PI) * ((mid - t) / (2.0 * PI)).round();
                ((t - from) / (to - from)).clamp(0.0, 1.0)
            }
        };
        (s, self.point(s))
    }
}

/// The boundary condition on a side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SideKind {
    /// A mirror line of the periodic array: no flow across it relative to its own
    /// motion, no tangential traction, no gas flux. `normal` is the unit outward normal
    /// and `offset = normal·x` on the line (0 for lines through the expansion centre).
    Mirror {
        /// Unit outward normal.
        normal: Point,
        /// `normal · x` on the line.
        offset: f64,
    },
    /// The surface of bubble `index` (0-based): traction (16), Henry's law (17).
    Bubble {
        /// Which bubble.
        index: usize,
    },
    /// An outer boundary at ambient pressure: zero traction, no gas flux.
    Free,
}

/// One side of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    /// Its geometry.
    pub curve: Curve,
    /// Its boundary condition.
    pub kind: SideKind,
}

/// A bubble cut by the domain: the sector of it that lies inside the cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BubbleSector {
    /// Centre (a corner of the cell, on its mirror lines).
    pub centre: Point,
    /// Fraction of the bubble inside the domain (1/12, 1/6, ...): the weight of its gas balance.
    pub weight: f64,
    /// Initial radius.
    pub radius: f64,
}

/// A fluid domain: a counter-clockwise loop of sides, and the bubbles it cuts.
#[derive(Debug, Clone, PartialEq)]
pub struct Domain {
    /// Sides in counter-clockwise order; side k ends where side k+1 starts.
    pub sides: Vec<Side>,
    /// The bubbles, indexed by [`SideKind::Bubble::index`].
    pub bubbles: Vec<BubbleSector>,
    /// Area of the whole cell (fluid plus bubble sectors), for the expansion balance.
    pub cell_area: f64,
}

fn mirror(from: Point, to: Point) -> Side {
    let t = [to[0] - from[0], to[1] - from[1]];
    let l = t[0].hypot(t[1]);
    // Counter-clockwise loop: the outward normal is the tangent turned clockwise.
    let normal = [t[1] / l, -t[0] / l];
    let offset = normal[0] * from[0] + normal[1] * from[1];
    let offset = if offset.abs() < 1e-14 * l { 0.0 } else { offset };
    Side {
        curve: Curve::Line { from, to },
        kind: SideKind::Mirror { normal, offset },
    }
}

fn arc(centre: Point, radius: f64, from: f64, to: f64, index: usize) -> Side {
    Side {
        curve: Curve::Arc {
            centre,
            radius,
            from,
            to,
        },
        kind: SideKind::Bubble { index },
    }
}

impl Domain {
    /// The bidisperse hexagonal unit cell of Fig. 1 (SPEC §3).
    pub fn hex_cell(cell: &HexCell) -> Self {
        let d = cell.spacing;
        let s3 = 3f64.sqrt();
        let (r1, r2) = (cell.r1, cell.r2);
        let o1 = [0.0, 0.0];
        let o2 = [d, 0.0];
        let a = [0.75 * d, 0.25 * s3 * d];
        let d_pt = [r1, 0.0];
        let e_pt = [r1 * (PI / 6.0).cos(), r1 * (PI / 6.0).sin()];
        let c_pt = [d - r2, 0.0];
        let b_pt = [d - 0.5 * r2, 0.5 * s3 * r2];
        Self {
            sides: vec![
                mirror(d_pt, c_pt),
                // Around O2 clockwise (as seen from the fluid, which lies outside the bubble).
                arc(o2, r2, PI, 2.0 * PI / 3.0, 1),
                mirror(b_pt, a),
                mirror(a, e_pt),
                arc(o1, r1, PI / 6.0, 0.0, 0),
            ],
            bubbles: vec![
                BubbleSector {
                    centre: o1,
                    weight: 1.0 / 12.0,
                    radius: r1,
                },
                BubbleSector {
                    centre: o2,
                    weight: 1.0 / 6.0,
                    radius: r2,
                },
            ],
            cell_area: cell.domain_area(),
        }
    }

    /// The monodisperse cell of ref. \[5\]: one third of the bidisperse triangle, with 1/12
    /// of one bubble of `radius` at the 30° corner, lattice spacing `spacing`.
    pub fn monodisperse_cell(spacing: f64, radius: f64) -> Self {
        let d = spacing;
        let m = [0.5 * d, 0.0];
        let t = [0.5 * d, 0.5 * d / 3f64.sqrt()];
        let d_pt = [radius, 0.0];
        let e_pt = [radius * (PI / 6.0).cos(), radius * (PI / 6.0).sin()];
        Self {
            sides: vec![
                mirror(d_pt, m),
                mirror(m, t),
                mirror(t, e_pt),
                arc([0.0, 0.0], radius, PI / 6.0, 0.0, 0),
            ],
            bubbles: vec![BubbleSector {
                centre: [0.0, 0.0],
                weight: 1.0 / 12.0,
                radius,
            }],
            cell_area: 0.5 * m[0] * t[1],
        }
    }

    /// A wedge of angle `angle` of the annulus `r_in < r < r_out` about the origin: a
    /// bubble of radius `r_in` (side kind Bubble 0), mirrors on the two radii, a free
    /// outer arc. The weight of the bubble is `angle/2π`.
    pub fn annular_sector(r_in: f64, r_out: f64, angle: f64) -> Self {
        let (c, s) = (angle.cos(), angle.sin());
        Self {
            sides: vec![
                mirror([r_in, 0.0], [r_out, 0.0]),
                Side {
                    curve: Curve::Arc {
                        centre: [0.0, 0.0],
                        radius: r_out,
                        from: 0.0,
                        to: angle,
                    },
                    kind: SideKind::Free,
                },
                mirror([r_out * c, r_out * s], [r_in * c, r_in * s]),
                arc([0.0, 0.0], r_in, angle, 0.0, 0),
            ],
            bubbles: vec![BubbleSector {
                centre: [0.0, 0.0],
                weight: angle / (2.0 * PI),
                radius: r_in,
            }],
            cell_area: 0.5 * angle * r_out * r_out,
        }
    }

    /// Exact fluid area of the domain (shoelace over sides, with the circular segments).
    pub fn fluid_area(&self) -> f64 {
        let mut area = 0.0;
        for side in &self.sides {
            match side.curve {
                Curve::Line { from, to } => area += 0.5 * (from[0] * to[1] - to[0] * from[1]),
                Curve::Arc {
                    centre,
                    radius,
                    from,
                    to,
                } => {
                    // ∮ x dy − y dx / 2 along the arc.
                    let (c0, c1) = (centre[0], centre[1]);
                    let dt = to - from;
                    area += 0.5
                        * (radius * radius * dt
                            + c0 * radius * (to.sin() - from.sin())
                            + c1 * radius * (from.cos() - to.cos()));
                }
            }
        }
        area
    }

    /// Check the loop closes and is counter-clockwise.
    pub fn validate(&self) -> Result<(), String> {
        let n = self.sides.len();
        for k in 0..n {
            let e = self.sides[k].curve.end();
            let s = self.sides[(k + 1) % n].curve.start();
            if (e[0] - s[0]).hypot(e[1] - s[1]) > 1e-12 {
                return Err(format!(
                    "side {k} ends at {e:?} but side {} starts at {s:?}",
                    (k + 1) % n
                ));
            }
        }
        if self.fluid_area() <= 0.0 {
            return Err("the loop of sides is not counter-clockwise (non-positive area)".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::geometry::Configuration;

    #[test]
    fn hex_cell_areas_match_spec_table() {
        for (conf, af) in [
            (Configuration::TwoLargeOneSmall, 1.3595),
            (Configuration::OneLargeTwoSmall, 1.5559),
        ] {
            let cell = HexCell::paper(conf, 3.0);
            let dom = Domain::hex_cell(&cell);
            dom.validate().unwrap();
            assert!((dom.fluid_area() - cell.fluid_area()).abs() < 1e-13);
            assert!((dom.fluid_area() - af).abs() < 1e-4);
        }
    }

    #[test]
    fn mirror_offsets_are_zero_through_the_origin() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let offsets: Vec<f64> = dom
            .sides
            .iter()
            .filter_map(|s| match s.kind {
                SideKind::Mirror { offset, .. } => Some(offset),
                _ => None,
            })
            .collect();
        // CD and EA pass through O1; AB lies at |O1A| = d√3/2.
        assert_eq!(offsets[0], 0.0);
        assert!((offsets[1] - 1.5 * 3f64.sqrt()).abs() < 1e-14);
        assert_eq!(offsets[2], 0.0);
    }

    #[test]
    fn other_domains_close_and_have_exact_areas() {
        let m = Domain::monodisperse_cell(3.0, 1.0);
        m.validate().unwrap();
        let tri = 3.0 * 3.0 * 3f64.sqrt() / 8.0 / 3.0;
        assert!((m.cell_area - tri).abs() < 1e-14);
        assert!((m.fluid_area() - (tri - PI / 12.0)).abs() < 1e-13);
        let s = Domain::annular_sector(0.5, 2.0, PI / 6.0);
        s.validate().unwrap();
        assert!((s.fluid_area() - (PI / 12.0) * (4.0 - 0.25)).abs() < 1e-13);
    }
}
