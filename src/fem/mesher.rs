//! Meshing a [`Domain`] into six-node triangles with spade's constrained Delaunay refinement.
//!
//! [`mesh_domain`] turns the loop of sides of a domain into a [`Mesh`] in seven steps:
//!
//! 1. **Boundary discretisation.** Each arc is cut into pieces whose length follows the
//!    target size `h(x) = min(h_max, size(x))`: we march along it accumulating `∫ ds / h`
//!    and cut it into `n = ⌈∫ ds / h⌉` pieces of equal `∫ ds / h` (at least two pieces,
//!    and enough that each chord spans at most 15°). A [`Curve::Chain`] (the P2 boundary of
//!    a moved mesh, when remeshing) is cut the same way at equal steps of
//!    `∫ max(1/h, |dθ/ds|/15°) ds`, so its pieces also turn by at most about 15° wherever the
//!    deformed surface curves, and its own (possibly bunched) nodes play no part. A straight
//!    side is given to spade as *one* segment: spade splits it itself during refinement, to
//!    the local size, because the interior refinement below encroaches it (see the
//!    pitfalls). Every input segment remembers the side it came from (the *registry*), and
//!    the parameter range it spans on it.
//! 2. **Constrained Delaunay triangulation** of the closed chord polygon, refined by spade
//!    with the angle limit `min_angle_deg` and the maximum area `(√3/4) h_max²` (the
//!    area of the equilateral triangle of edge `h_max`).
//! 3. **Size field.** spade has no sizing function, so we add one: while a triangle of the
//!    domain has its longest edge above `1.3 h(centroid)`, its centroid is inserted, and
//!    spade's refinement then restores the angle bound; a few rounds suffice since every
//!    round shrinks the offending triangles by a factor of about √3.
//! 4. **Classification.** The faces of the domain are the faces that cannot be reached
//!    from the convex hull without crossing a constraint edge (a flood fill).
//! 5. **Boundary recovery.** Walking the constraint loop from the first input vertex
//!    gives every boundary edge in counter-clockwise order with the fluid on its left, and
//!    its input segment, hence its side. Vertices that spade inserted when it split a
//!    constraint lie on a chord; they are projected onto their side ([`Curve::project`]),
//!    so they lie exactly on the circle of an arc; on a chain, onto the stretch of it that
//!    their input segment spans ([`Chain::project_between`]), so that a side which comes back
//!    close to itself (a neck) cannot send a point to the wrong stretch of it.
//! 6. **Renumbering.** Vertices used by domain faces are numbered first (in spade's
//!    order), then one midpoint node per edge in order of first appearance. The midpoint of
//!    a boundary edge on an arc is the arc point at the mid-angle of its end vertices, on a
//!    chain the point halfway in arc length between them, so elements along a bubble are
//!    isoparametric; all other midpoints are straight.
//! 7. **Assembly** of the [`Mesh`] (side kinds and bubbles copied from the domain), which is
//!    checked with [`Mesh::validate`] before it is returned.
//!
//! # spade pitfalls, and how they are avoided here
//!
//! * **`exclude_outer_faces` can misbehave** (with constraints that are not closed loops,
//!   it has been seen to exclude every face and report success). We pass it only because
//!   our constraints are exactly one closed loop, the documented case, and it avoids
//!   refining the bubble interiors; but the faces we keep are classified by our own flood
//!   fill, and after every refinement the set spade excluded is compared with ours: any
//!   disagreement is a [`MeshError::Spade`], never a wrong mesh. (Refining without the
//!   exclusion is no fallback: the thin circular segments between an arc and its chord on
//!   the hull have tiny input angles, and spade refines them without end.)
//! * **The vertex budget silently truncates refinement** (spade's default is ten times
//!   the current vertex count, and it then reports `refinement_complete == false` without
//!   failing). Every call sets `with_max_additional_vertices` to what is left of
//!   [`MeshOptions::max_vertices`], and an incomplete refinement is a
//!   [`MeshError::BudgetExceeded`], never a silently coarser mesh.
//! * **No sizing field**: step 3 above.
//! * **Constraint sub-edges lose their tags** (spade gives split constraint edges default
//!   data): sides are recovered from our own registry of input segments by the boundary
//!   walk of step 5, which also checks that the constraints still form one simple loop.
//! * **Acute corners refine without grace.** Where a side meets the next at an angle well
//!   below 60°, spade's angle-limited refinement cascades into the corner (a graded fan of
//!   ever shorter edges). The paper's corners are 90° or more, and in the moving mesh a bubble
//!   meets its mirrors at right angles by symmetry; a chain from a badly distorted mesh
//!   (a few strongly bent quadratic edges) may not, so remesh before that happens.
//! * **Near-collinear input points make sliver faces.** Points computed on a slanted
//!   straight side are off the line by rounding, so spade builds zero-area triangles
//!   outside the loop between them; later, spade's check that a constraint split point is
//!   on the correct side of those slivers fails at random, the split is abandoned, and the
//!   skinny interior triangle that asked for it is silently left (we saw 9° angles). Hence
//!   straight sides are single segments: spade's own splits insert the new vertex
//!   *topologically* on the edge, and no sliver ever forms.
//!
//! The output is deterministic: spade is deterministic for a given input, and all our
//! orderings come from spade's indices, never from hash-map iteration.

use super::domain::{Chain, Curve, Domain, Point};
use super::mesh::{BoundaryEdge, Mesh};
use spade::handles::{FixedDirectedEdgeHandle, FixedVertexHandle};
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};
use std::f64::consts::PI;

/// Largest angle (radians) subtended by one boundary piece of an arc: 15°.
const MAX_ARC_PIECE_ANGLE: f64 = PI / 12.0;
/// A triangle is too big for the size field if its longest edge exceeds this times `h(centroid)`.
const SIZE_TOLERANCE: f64 = 1.3;
/// Maximum area given to spade, as a multiple of the equilateral area `(√3/4) h_max²`.
const AREA_FACTOR: f64 = 1.0;
/// Cap on the rounds of centroid insertion of the size-field loop.
const MAX_SIZE_ROUNDS: usize = 64;
/// Marching step along a side when integrating `∫ ds / h`, as a fraction of the local `h`.
const SAMPLING_STEP: f64 = 0.1;

/// Options of [`mesh_domain`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    /// Target edge length where the size field does not ask for less: the size used is
    /// `min(h_max, size(x))`. Must be finite and positive.
    pub h_max: f64,
    /// Angle limit of spade's Delaunay refinement, in degrees, in `(0, 33]` (default 25).
    /// Since no input angle of the paper's domains is below 60°, this bound holds for
    /// every triangle, up to the small change made by projecting boundary vertices onto arcs.
    pub min_angle_deg: f64,
    /// Budget of triangulation vertices (including the few spade places outside the
    /// domain). Needing more is a [`MeshError::BudgetExceeded`], not a silent stop.
    pub max_vertices: usize,
}

impl Default for MeshOptions {
    /// `h_max = 0.1`, a 25° angle limit and a budget of two million vertices.
    fn default() -> Self {
        Self {
            h_max: 0.1,
            min_angle_deg: 25.0,
            max_vertices: 2_000_000,
        }
    }
}

impl MeshOptions {
    /// The default options with target edge length `h`: a uniform mesh when no size field is given.
    pub fn with_h(h: f64) -> Self {
        Self {
            h_max: h,
            ..Self::default()
        }
    }

    /// Check every option is in its allowed range; the error names the offending field.
    pub fn validate(&self) -> Result<(), MeshError> {
        if !(self.h_max.is_finite() && self.h_max > 0.0) {
            return Err(MeshError::InvalidOption {
                field: "h_max",
                value: self.h_max.to_string(),
                allowed: "a finite length > 0",
            });
        }
        if !(self.min_angle_deg > 0.0 && self.min_angle_deg <= 33.0) {
            return Err(MeshError::InvalidOption {
                field: "min_angle_deg",
                value: self.min_angle_deg.to_string(),
                allowed: "an angle in (0, 33] degrees (Delaunay refinement need not terminate above ~33°)",
            });
        }
        if self.max_vertices < 3 {
            return Err(MeshError::InvalidOption {
                field: "max_vertices",
                value: self.max_vertices.to_string(),
                allowed: "at least 3",
            });
        }
        Ok(())
    }
}

/// A size field: the target edge length `h(x)` at a point. The mesher uses
/// `min(h_max, h(x))`; values must be positive (`+∞` means "no constraint here").
pub type SizeField<'a> = &'a (dyn Fn([f64; 2]) -> f64 + Sync);

/// Why a domain could not be meshed.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum MeshError {
    /// A field of [`MeshOptions`] is out of range.
    #[error("invalid mesh option `{field}` = {value}: allowed is {allowed}")]
    InvalidOption {
        /// Name of the field.
        field: &'static str,
        /// The value given.
        value: String,
        /// What would have been accepted.
        allowed: &'static str,
    },
    /// The size field returned a value that is not a positive length.
    #[error("invalid size field: h({at:?}) = {value}, but it must be > 0 (or +inf)")]
    InvalidSizeField {
        /// Where it was evaluated.
        at: Point,
        /// What it returned.
        value: f64,
    },
    /// The domain is not a simple closed counter-clockwise loop of sides.
    #[error("invalid domain: {0}")]
    InvalidDomain(String),
    /// spade rejected an input or produced a triangulation we cannot use.
    #[error("spade failure: {0}")]
    Spade(String),
    /// Meshing needs more vertices than [`MeshOptions::max_vertices`].
    #[error(
        "vertex budget exceeded during {stage}: max_vertices = {max_vertices} is not enough \
         (at least {reached} were needed); raise max_vertices or h_max"
    )]
    BudgetExceeded {
        /// What was being done: "boundary discretisation", "refinement" or "size-field refinement".
        stage: &'static str,
        /// The budget.
        max_vertices: usize,
        /// A lower bound on the vertices needed.
        reached: usize,
    },
    /// The size-field loop reached its cap on rounds with triangles still too big.
    #[error(
        "size-field refinement incomplete after {rounds} rounds: {remaining} triangles still have \
         an edge longer than 1.3 h(centroid)"
    )]
    RefinementIncomplete {
        /// Rounds done.
        rounds: usize,
        /// Triangles still too big.
        remaining: usize,
    },
    /// The mesh built failed [`Mesh::validate`] (a bug, or a degenerate domain).
    #[error("the generated mesh is inconsistent: {0}")]
    InvalidMesh(String),
}

/// Mesh `domain` with six-node triangles (see the [module documentation](self) for the method).
///
/// `size`, if given, is the target edge length `h(x)`; it is capped by `options.h_max`.
/// The domain's interior is the interior of its loop of sides. The result has passed
/// [`Mesh::validate`]; arc vertices and arc midpoints lie on their circles to rounding.
pub fn mesh_domain(domain: &Domain, options: &MeshOptions, size: Option<SizeField>) -> Result<Mesh, MeshError> {
    build(domain, options, size).map(|(mesh, _)| mesh)
}

/// Diagnostics of one build (used by the tests).
#[derive(Debug, Clone, Copy, Default)]
struct Stats {
    /// Vertices of the whole triangulation, including those outside the domain.
    cdt_vertices: usize,
    /// Rounds of centroid insertion that inserted something.
    size_rounds: usize,
    /// Domain triangles still above the size tolerance (their centroids were skipped).
    oversize_left: usize,
}

/// The target size `min(h_max, size(x))`, with the size field's values checked.
struct Sizer<'a> {
    h_max: f64,
    field: Option<SizeField<'a>>,
}

impl Sizer<'_> {
    fn at(&self, p: Point) -> Result<f64, MeshError> {
        match self.field {
            None => Ok(self.h_max),
            Some(f) => {
                let h = f(p);
                if h.is_nan() || h <= 0.0 {
                    Err(MeshError::InvalidSizeField { at: p, value: h })
                } else {
                    Ok(h.min(self.h_max))
                }
            }
        }
    }
}

type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

fn build(domain: &Domain, options: &MeshOptions, size: Option<SizeField>) -> Result<(Mesh, Stats), MeshError> {
    options.validate()?;
    domain.validate().map_err(MeshError::InvalidDomain)?;
    if domain.sides.len() < 2 {
        return Err(MeshError::InvalidDomain(format!(
            "a loop needs at least 2 sides, this one has {}",
            domain.sides.len()
        )));
    }
    let sizer = Sizer {
        h_max: options.h_max,
        field: size,
    };
    let budget = options.max_vertices;

    // (1) Boundary points and the registry segment -> side. Segment j runs from point j to
    // point j + 1 (cyclically); each side contributes its start point and interior points.
    // Segment j also remembers the parameter range (s_j, s_j+1) it spans on its side.
    let mut points: Vec<Point> = Vec::new();
    let mut segment_side: Vec<usize> = Vec::new();
    let mut segment_range: Vec<(f64, f64)> = Vec::new();
    for (k, side) in domain.sides.iter().enumerate() {
        let params = side_parameters(&side.curve, &sizer, budget)?;
        for (i, &s) in params.iter().enumerate() {
            points.push(side.curve.point(s));
            segment_side.push(k);
            segment_range.push((s, params.get(i + 1).copied().unwrap_or(1.0)));
        }
        if points.len() > budget {
            return Err(MeshError::BudgetExceeded {
                stage: "boundary discretisation",
                max_vertices: budget,
                reached: points.len(),
            });
        }
    }
    let n_input = points.len();

    // (2) The constrained Delaunay triangulation of the chord polygon.
    let mut cdt = Cdt::new();
    let mut handles: Vec<FixedVertexHandle> = Vec::with_capacity(n_input);
    for p in &points {
        let h = cdt
            .insert(Point2::new(p[0], p[1]))
            .map_err(|e| MeshError::Spade(format!("cannot insert boundary point {p:?}: {e}")))?;
        handles.push(h);
    }
    if cdt.num_vertices() != n_input {
        return Err(MeshError::InvalidDomain(
            "two boundary points coincide (a side is too short or the loop touches itself)".into(),
        ));
    }
    // Input vertex of each spade vertex (None for Steiner points).
    let mut input_of: Vec<Option<usize>> = vec![None; n_input];
    for (j, h) in handles.iter().enumerate() {
        input_of[h.index()] = Some(j);
    }
    for j in 0..n_input {
        let (a, b) = (handles[j], handles[(j + 1) % n_input]);
        if !cdt.can_add_constraint(a, b) {
            return Err(MeshError::InvalidDomain(format!(
                "the boundary crosses itself (segment {j} of side {})",
                segment_side[j]
            )));
        }
        cdt.add_constraint(a, b);
        if !cdt.exists_constraint(a, b) {
            return Err(MeshError::InvalidDomain(format!(
                "segment {j} of side {} passes through another boundary point",
                segment_side[j]
            )));
        }
    }

    let max_area = AREA_FACTOR * 0.25 * 3f64.sqrt() * options.h_max * options.h_max;
    let refine = |cdt: &mut Cdt, stage: &'static str| -> Result<Vec<bool>, MeshError> {
        let have = cdt.num_vertices();
        let result = cdt.refine(
            RefinementParameters::<f64>::new()
                .with_angle_limit(AngleLimit::from_deg(options.min_angle_deg))
                .with_max_allowed_area(max_area)
                // Pitfall G2: the default budget silently truncates; set it and check it.
                .with_max_additional_vertices(budget.saturating_sub(have))
                .exclude_outer_faces(true),
        );
        if !result.refinement_complete {
            return Err(MeshError::BudgetExceeded {
                stage,
                max_vertices: budget,
                reached: cdt.num_vertices(),
            });
        }
        // (4) Our own classification, compared with spade's (pitfall G1).
        let outside = outside_faces(cdt);
        let n_out = outside.iter().filter(|&&o| o).count();
        if result.excluded_faces.len() != n_out || result.excluded_faces.iter().any(|f| !outside[f.index()]) {
            return Err(MeshError::Spade(format!(
                "exclude_outer_faces excluded {} faces where the flood fill from the convex hull finds {n_out} \
                 outside the boundary loop",
                result.excluded_faces.len()
            )));
        }
        Ok(outside)
    };

    let mut outside = refine(&mut cdt, "refinement")?;

    // (3) The size field: insert centroids of triangles too big for h, then refine again.
    let mut stats = Stats::default();
    loop {
        let mut centroids: Vec<Point2<f64>> = Vec::new();
        let mut oversize = 0;
        for face in cdt.inner_faces() {
            if outside[face.fix().index()] {
                continue;
            }
            let p = face.positions();
            let c = Point2::new((p[0].x + p[1].x + p[2].x) / 3.0, (p[0].y + p[1].y + p[2].y) / 3.0);
            let h = sizer.at([c.x, c.y])?;
            let longest = (0..3)
                .map(|k| p[k].distance_2(p[(k + 1) % 3]))
                .fold(0.0, f64::max)
                .sqrt();
            if longest <= SIZE_TOLERANCE * h {
                continue;
            }
            oversize += 1;
            // Skip centroids that would encroach a boundary edge of this triangle which is
            // already fine enough (≤ 1.3 h at its midpoint): spade would split that edge and
            // over-refine the boundary. A boundary edge that is itself too long is split this
            // way on purpose: that is how straight sides, and arcs where the marching missed
            // a small feature of h, get their size.
            let mut encroaches_fine_boundary = false;
            for e in face.adjacent_edges() {
                if !e.is_constraint_edge() {
                    continue;
                }
                let [a, b] = e.positions();
                let m = Point2::new(0.5 * (a.x + b.x), 0.5 * (a.y + b.y));
                let l2 = a.distance_2(b);
                if c.distance_2(m) < 0.25 * l2 && l2.sqrt() <= SIZE_TOLERANCE * sizer.at([m.x, m.y])? {
                    encroaches_fine_boundary = true;
                }
            }
            if !encroaches_fine_boundary {
                centroids.push(c);
            }
        }
        stats.oversize_left = oversize;
        if centroids.is_empty() {
            break;
        }
        if stats.size_rounds == MAX_SIZE_ROUNDS {
            return Err(MeshError::RefinementIncomplete {
                rounds: stats.size_rounds,
                remaining: oversize,
            });
        }
        stats.size_rounds += 1;
        if cdt.num_vertices() + centroids.len() > budget {
            return Err(MeshError::BudgetExceeded {
                stage: "size-field refinement",
                max_vertices: budget,
                reached: cdt.num_vertices() + centroids.len(),
            });
        }
        for c in centroids {
            cdt.insert(c)
                .map_err(|e| MeshError::Spade(format!("cannot insert centroid {c:?}: {e}")))?;
        }
        outside = refine(&mut cdt, "size-field refinement")?;
    }
    stats.cdt_vertices = cdt.num_vertices();

    // (5) Walk the boundary loop: edges in CCW order with the fluid on the left.
    let walk = walk_boundary(&cdt, &outside, &handles, &input_of, n_input)?;

    // Vertex positions; Steiner points on the boundary projected onto their side (on a
    // chain, onto the stretch of it between the ends of their input segment), with their
    // parameters on the side.
    let mut pos: Vec<Point> = cdt.vertices().map(|v| [v.position().x, v.position().y]).collect();
    let is_input = |v: usize| v < n_input && input_of[v].is_some();
    let mut steiner_param = vec![f64::NAN; cdt.num_vertices()];
    for &(e, seg) in &walk {
        let to = cdt.directed_edge(e).to().fix().index();
        if !is_input(to) {
            let (s, p) = match &domain.sides[segment_side[seg]].curve {
                Curve::Chain(chain) => chain.project_between(pos[to], segment_range[seg].0, segment_range[seg].1),
                curve => curve.project(pos[to]),
            };
            pos[to] = p;
            steiner_param[to] = s;
        }
    }

    // (6) Renumbering: vertices used by domain faces, in spade order; then midpoints.
    let mut vertex_new = vec![usize::MAX; cdt.num_vertices()];
    for face in cdt.inner_faces().filter(|f| !outside[f.fix().index()]) {
        for v in face.vertices() {
            vertex_new[v.fix().index()] = 0;
        }
    }
    let mut nodes: Vec<Point> = Vec::new();
    for (v, slot) in vertex_new.iter_mut().enumerate() {
        if *slot == 0 {
            *slot = nodes.len();
            nodes.push(pos[v]);
        }
    }
    let n_vertices = nodes.len();

    // Side of each boundary (undirected) edge, and the parameters of its ends on the side.
    let mut edge_side = vec![usize::MAX; cdt.num_undirected_edges()];
    let mut edge_params = vec![(f64::NAN, f64::NAN); cdt.num_undirected_edges()];
    for &(e, seg) in &walk {
        let u = e.as_undirected().index();
        edge_side[u] = segment_side[seg];
        let edge = cdt.directed_edge(e);
        let (from, to) = (edge.from().fix().index(), edge.to().fix().index());
        // An input vertex starting the edge is the start of segment `seg`; one ending it
        // is the start of the next segment, at the end of this segment's range.
        let sa = if is_input(from) {
            segment_range[seg].0
        } else {
            steiner_param[from]
        };
        let sb = if is_input(to) {
            segment_range[seg].1
        } else {
            steiner_param[to]
        };
        edge_params[u] = (sa, sb);
    }
    let mut edge_mid = vec![usize::MAX; cdt.num_undirected_edges()];
    let mut face_new = vec![usize::MAX; cdt.num_all_faces()];
    let mut triangles: Vec<[usize; 6]> = Vec::new();
    for face in cdt.inner_faces().filter(|f| !outside[f.fix().index()]) {
        let vs = face.vertices().map(|v| v.fix().index());
        let es = face.adjacent_edges();
        let mut tri = [0; 6];
        for k in 0..3 {
            tri[k] = vertex_new[vs[k]];
            let u = es[k].as_undirected().fix().index();
            if edge_mid[u] == usize::MAX {
                edge_mid[u] = nodes.len();
                let (a, b) = (pos[vs[k]], pos[vs[(k + 1) % 3]]);
                let mid = match edge_side.get(u).copied().filter(|&s| s != usize::MAX) {
                    Some(side) => match &domain.sides[side].curve {
                        curve @ Curve::Arc { .. } => {
                            let (sa, sb) = (curve.project(a).0, curve.project(b).0);
                            curve.point(0.5 * (sa + sb))
                        }
                        // Halfway in arc length between the ends.
                        Curve::Chain(chain) => chain.point(0.5 * (edge_params[u].0 + edge_params[u].1)),
                        Curve::Line { .. } => [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
                    },
                    None => [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])],
                };
                nodes.push(mid);
            }
            tri[3 + k] = edge_mid[u];
        }
        face_new[face.fix().index()] = triangles.len();
        triangles.push(tri);
    }

    // (7) Boundary edges in walk order, fluid on the left.
    let mut boundary_edges = Vec::with_capacity(walk.len());
    for &(e, seg) in &walk {
        let edge = cdt.directed_edge(e);
        let face = edge
            .face()
            .as_inner()
            .ok_or_else(|| MeshError::Spade("a boundary edge has no inner face".into()))?;
        let local_edge = face
            .adjacent_edges()
            .iter()
            .position(|d| d.fix() == e)
            .ok_or_else(|| MeshError::Spade("a boundary edge is not an edge of its face".into()))?;
        let triangle = face_new[face.fix().index()];
        let tri = triangles[triangle];
        boundary_edges.push(BoundaryEdge {
            nodes: [tri[local_edge], tri[(local_edge + 1) % 3], tri[3 + local_edge]],
            side: segment_side[seg],
            triangle,
            local_edge,
        });
    }

    let mesh = Mesh {
        nodes,
        n_vertices,
        triangles,
        boundary_edges,
        sides: domain.sides.iter().map(|s| s.kind).collect(),
        bubbles: domain.bubbles.clone(),
    };
    mesh.validate().map_err(MeshError::InvalidMesh)?;
    Ok((mesh, stats))
}

/// Parameters `0 = s_0 < s_1 < … < s_{n-1} < 1` of the boundary points of one side (the end
/// point belongs to the next side). A straight side gives `[0]` (one segment); an arc has
/// equal `∫ ds / h` between consecutive points, `n ≥ ⌈∫ ds / h⌉`, `n ≥ 2`, and chords of at
/// most 15°.
fn side_parameters(curve: &Curve, sizer: &Sizer, budget: usize) -> Result<Vec<f64>, MeshError> {
    let length = curve.length();
    if length.is_nan() || length <= 0.0 {
        return Err(MeshError::InvalidDomain(format!("a side has length {length}")));
    }
    let angle = match curve {
        // One constraint segment, split by spade itself (see the module docs: slivers).
        Curve::Line { .. } => return Ok(vec![0.0]),
        Curve::Chain(chain) => return chain_parameters(chain, sizer, budget),
        Curve::Arc { from, to, .. } => (to - from).abs(),
    };
    let table = boundary_measure(&|s| curve.point(s), length, sizer, budget, false)?;
    let acc = table[table.len() - 1].1;
    let n = ((acc - 1e-9).ceil() as usize)
        .max(2)
        .max((angle / MAX_ARC_PIECE_ANGLE - 1e-9).ceil() as usize);
    Ok(equidistribute(&table, n))
}

/// `n` parameters `0 = s_0 < … < s_{n-1}` at equal steps of the cumulative measure
/// `table = [(s, ∫_0^s ρ)]`, interpolated linearly.
fn equidistribute(table: &[(f64, f64)], n: usize) -> Vec<f64> {
    let acc = table[table.len() - 1].1;
    let mut params = Vec::with_capacity(n);
    params.push(0.0);
    let mut j = 0;
    for k in 1..n {
        let target = acc * k as f64 / n as f64;
        while table[j + 1].1 < target {
            j += 1;
        }
        let ((sa, ca), (sb, cb)) = (table[j], table[j + 1]);
        params.push(if cb > ca {
            sa + (sb - sa) * (target - ca) / (cb - ca)
        } else {
            sb
        });
    }
    params
}

/// The boundary parameters of a [`Chain`]: points at equal steps of the measure
/// `∫ max(1/h, |dθ/ds| / 15°) ds`, so that each piece is at most about `h` long *and*
/// turns by at most about 15°, with at least two pieces. The march steps by a tenth of the
/// local `h` (at most 1/16 of the side); θ is the direction of the chord of each step, so
/// the kinks between the chain's quadratic pieces count with their angle, and features
/// shorter than a step (such as the hairpin a quadratic piece makes near an end when its
/// midpoint sits close to a quarter of the way along it) are ignored.
fn chain_parameters(chain: &Chain, sizer: &Sizer, budget: usize) -> Result<Vec<f64>, MeshError> {
    let table = boundary_measure(&|s| chain.point(s), chain.length(), sizer, budget, true)?;
    let n = ((table[table.len() - 1].1 - 1e-9).ceil() as usize).max(2);
    Ok(merge_collinear(chain, equidistribute(&table, n)))
}

/// The cumulative measure `[(s, ∫_0^s ρ)]` along the side `point(s)`, `s ∈ [0, 1]`, of
/// length `length`, for [`equidistribute`]: ρ = 1/h integrated by the trapezoidal rule,
/// with `count_turns` the larger of that and the turn of the chord direction over 15°
/// (for chains, whose kinks must count). The march steps by a tenth of the local h, at
/// most 1/16 of the side; a measure beyond `budget` points is an error.
fn boundary_measure(
    point: &dyn Fn(f64) -> Point,
    length: f64,
    sizer: &Sizer,
    budget: usize,
    count_turns: bool,
) -> Result<Vec<(f64, f64)>, MeshError> {
    let turn = |a: Point, b: Point| (a[0] * b[1] - a[1] * b[0]).atan2(a[0] * b[0] + a[1] * b[1]).abs();
    let mut table = vec![(0.0, 0.0)];
    let (mut s, mut acc) = (0.0, 0.0);
    let mut x0 = point(0.0);
    let mut h0 = sizer.at(x0)?;
    let mut previous: Option<Point> = None;
    while s < 1.0 {
        let s1 = (s + (SAMPLING_STEP * h0 / length).min(1.0 / 16.0)).min(1.0);
        let x1 = point(s1);
        let h1 = sizer.at(x1)?;
        let chord = [x1[0] - x0[0], x1[1] - x0[1]];
        let by_size = 0.5 * (1.0 / h0 + 1.0 / h1) * (s1 - s) * length;
        acc += match previous {
            Some(p) if count_turns => by_size.max(turn(p, chord) / MAX_ARC_PIECE_ANGLE),
            _ => by_size,
        };
        table.push((s1, acc));
        if acc > budget as f64 {
            return Err(MeshError::BudgetExceeded {
                stage: "boundary discretisation",
                max_vertices: budget,
                reached: acc as usize,
            });
        }
        (s, x0, h0, previous) = (s1, x1, h1, Some(chord));
    }
    Ok(table)
}

/// Relative distance from a chord below which boundary points count as collinear.
const COLLINEAR_TOLERANCE: f64 = 1e-9;

/// Drop the boundary points of a chain that lie on the chord between their neighbours to
/// within [`COLLINEAR_TOLERANCE`] of its length: a straight stretch of a chain (a flat film)
/// becomes one constraint segment, which spade splits itself, as it does straight sides
/// (the sliver pitfall of the module docs: points computed on a straight stretch are off it
/// by rounding only, and we saw 18° angles left behind). The first point always stays.
fn merge_collinear(chain: &Chain, params: Vec<f64>) -> Vec<f64> {
    let points: Vec<Point> = params
        .iter()
        .map(|&s| chain.point(s))
        .chain([chain.point(1.0)])
        .collect();
    let off_chord = |p: Point, a: Point, b: Point| {
        let d = [b[0] - a[0], b[1] - a[1]];
        let l = d[0].hypot(d[1]);
        ((p[0] - a[0]) * d[1] - (p[1] - a[1]) * d[0]).abs() / l > COLLINEAR_TOLERANCE * l
    };
    let mut keep = vec![0];
    let mut last = 0;
    for j in 1..params.len() {
        // Point j can go if every point after the last kept one, j included, is on the
        // chord from the last kept point to point j + 1.
        if (last + 1..=j).any(|m| off_chord(points[m], points[last], points[j + 1])) {
            keep.push(j);
            last = j;
        }
    }
    keep.into_iter().map(|k| params[k]).collect()
}

/// Faces outside the loop (indexed by spade face index): those reachable from the convex
/// hull without crossing a constraint edge. Our single simple loop has no holes, so every
/// other face is inside.
fn outside_faces(cdt: &Cdt) -> Vec<bool> {
    let mut outside = vec![false; cdt.num_all_faces()];
    let mut stack = Vec::new();
    for e in cdt.convex_hull() {
        for d in [e, e.rev()] {
            if let Some(f) = d.face().as_inner()
                && !d.is_constraint_edge()
            {
                stack.push(f.fix());
            }
        }
    }
    while let Some(f) = stack.pop() {
        if outside[f.index()] {
            continue;
        }
        outside[f.index()] = true;
        for e in cdt.face(f).adjacent_edges() {
            if e.is_constraint_edge() {
                continue;
            }
            if let Some(g) = e.rev().face().as_inner()
                && !outside[g.fix().index()]
            {
                stack.push(g.fix());
            }
        }
    }
    outside
}

/// The boundary loop as directed constraint edges with a domain face on the left, starting
/// at input vertex 0, each with its input segment (the registry key: a sub-edge of input
/// segment j belongs to segment j's side). Checks the constraints form one simple loop
/// visiting the input vertices in order.
fn walk_boundary(
    cdt: &Cdt,
    outside: &[bool],
    handles: &[FixedVertexHandle],
    input_of: &[Option<usize>],
    n_input: usize,
) -> Result<Vec<(FixedDirectedEdgeHandle, usize)>, MeshError> {
    let broken = |what: String| MeshError::Spade(format!("the boundary loop is broken after refinement: {what}"));
    let inside_left = |e: &spade::handles::DirectedEdgeHandle<'_, _, _, _, _>| {
        e.face().as_inner().is_some_and(|f| !outside[f.fix().index()])
    };
    let mut walk = Vec::new();
    let start = handles[0];
    let (mut v, mut seg) = (start, 0usize);
    loop {
        let mut forward = cdt
            .vertex(v)
            .out_edges()
            .filter(|e| e.is_constraint_edge() && inside_left(e) && !inside_left(&e.rev()));
        let e = forward
            .next()
            .ok_or_else(|| broken(format!("no forward boundary edge at vertex {}", v.index())))?;
        if forward.next().is_some() {
            return Err(broken(format!("two forward boundary edges at vertex {}", v.index())));
        }
        walk.push((e.fix(), seg));
        v = e.to().fix();
        if let Some(j) = input_of.get(v.index()).copied().flatten() {
            if j != (seg + 1) % n_input {
                return Err(broken(format!("input vertex {j} reached from segment {seg}")));
            }
            seg = j;
        }
        if v == start {
            break;
        }
        if walk.len() > cdt.num_undirected_edges() {
            return Err(broken("the walk does not close".into()));
        }
    }
    if seg != 0 || walk.len() != cdt.num_constraints() {
        return Err(broken(format!(
            "{} constraint edges, {} on the loop",
            cdt.num_constraints(),
            walk.len()
        )));
    }
    Ok(walk)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::domain::{Side, SideKind};
    use crate::fem::quality::{quality, triangle_angles};
    use crate::physics::geometry::{Configuration, HexCell};
    use std::time::Instant;

    fn domains() -> Vec<(&'static str, Domain)> {
        crate::fem::domain::examples()
    }

    fn build_stats(domain: &Domain, options: &MeshOptions, size: Option<SizeField>) -> (Mesh, Stats) {
        build(domain, options, size).unwrap()
    }

    fn area2(p: [Point; 3]) -> f64 {
        (p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1])
    }

    /// Area of the straight (vertex) triangles.
    fn straight_area(mesh: &Mesh) -> f64 {
        (0..mesh.triangles.len())
            .map(|t| 0.5 * area2(mesh.corner_points(t)))
            .sum()
    }

    /// det J of the quadratic map of triangle `tri` at reference point (xi, eta).
    fn det_j(mesh: &Mesh, tri: &[usize; 6], xi: f64, eta: f64) -> f64 {
        let l0 = 1.0 - xi - eta;
        // Derivatives of the P2 shape functions [N0..N5] with respect to xi and eta.
        let dxi = [
            1.0 - 4.0 * l0,
            4.0 * xi - 1.0,
            0.0,
            4.0 * (l0 - xi),
            4.0 * eta,
            -4.0 * eta,
        ];
        let deta = [
            1.0 - 4.0 * l0,
            0.0,
            4.0 * eta - 1.0,
            -4.0 * xi,
            4.0 * xi,
            4.0 * (l0 - eta),
        ];
        let mut j = [[0.0; 2]; 2];
        for k in 0..6 {
            let x = mesh.nodes[tri[k]];
            for d in 0..2 {
                j[d][0] += x[d] * dxi[k];
                j[d][1] += x[d] * deta[k];
            }
        }
        j[0][0] * j[1][1] - j[0][1] * j[1][0]
    }

    /// Exact area of the isoparametric six-node triangles: ∫ det J over the reference
    /// triangle; det J is quadratic, so the edge-midpoint rule (weights 1/6) is exact.
    fn p2_area(mesh: &Mesh) -> f64 {
        let rule = [(0.5, 0.0), (0.5, 0.5), (0.0, 0.5)];
        mesh.triangles
            .iter()
            .map(|tri| {
                rule.iter()
                    .map(|&(xi, eta)| det_j(mesh, tri, xi, eta) / 6.0)
                    .sum::<f64>()
            })
            .sum()
    }

    fn on_circle_error(mesh: &Mesh, side: &Side, e: &BoundaryEdge) -> f64 {
        match side.curve {
            Curve::Arc { centre, radius, .. } => e
                .nodes
                .iter()
                .map(|&n| ((mesh.nodes[n][0] - centre[0]).hypot(mesh.nodes[n][1] - centre[1]) - radius).abs())
                .fold(0.0, f64::max),
            Curve::Line { .. } | Curve::Chain(_) => 0.0,
        }
    }

    #[test]
    fn all_domains_mesh_validly_with_good_angles_and_exact_boundaries() {
        for (name, dom) in domains() {
            for h in [0.2, 0.1, 0.05] {
                let mesh = mesh_domain(&dom, &MeshOptions::with_h(h), None).unwrap();
                mesh.validate().unwrap();
                let q = quality(&mesh);
                eprintln!(
                    "{name} h={h}: {} triangles, {} vertices, min angle {:.2}°, max angle {:.2}°, \
                     max edge/h {:.3}, mean edge/h {:.3}",
                    q.n_triangles,
                    q.n_vertices,
                    q.min_angle_deg,
                    q.max_angle_deg,
                    q.max_edge_length / h,
                    mean_edge(&mesh) / h
                );
                // No input angle is below 60° and the projection onto arcs moves vertices by
                // at most the sagitta of a 15° chord, so the 25° bound holds nearly exactly.
                assert!(
                    q.min_angle_deg > 25.0 - 1.0,
                    "{name} h={h}: min angle {}",
                    q.min_angle_deg
                );
                assert!(q.min_area > 0.0);
                // The curved (isoparametric) elements are not inverted either: det J > 0 at
                // the vertices, the edge midpoints and the centroid (relative to the straight value).
                for (t, tri) in mesh.triangles.iter().enumerate() {
                    let flat = area2(mesh.corner_points(t));
                    for (xi, eta) in [
                        (0.0, 0.0),
                        (1.0, 0.0),
                        (0.0, 1.0),
                        (0.5, 0.0),
                        (0.5, 0.5),
                        (0.0, 0.5),
                        (1.0 / 3.0, 1.0 / 3.0),
                    ] {
                        assert!(det_j(&mesh, tri, xi, eta) > 0.5 * flat, "{name} h={h}: triangle {t}");
                    }
                }
                assert!(q.max_angle_deg < 180.0 - 2.0 * 24.0);
                // Uniform size: no edge above 1.3 h, and edges are not much finer than h.
                assert!(
                    q.max_edge_length <= SIZE_TOLERANCE * h + 1e-12,
                    "{name} h={h}: {}",
                    q.max_edge_length
                );
                let hmean = mean_edge(&mesh);
                assert!(hmean > 0.5 * h && hmean < h, "{name} h={h}: mean edge {hmean}");
                for (k, side) in dom.sides.iter().enumerate() {
                    let edges: Vec<&BoundaryEdge> = mesh.edges_on_side(k).collect();
                    assert!(edges.len() >= 2, "{name}: side {k} has {} edges", edges.len());
                    // Contiguous, from the side's start to its end, fluid on the left.
                    let first = mesh.nodes[edges[0].nodes[0]];
                    let last = mesh.nodes[edges[edges.len() - 1].nodes[1]];
                    assert!(dist(first, side.curve.start()) < 1e-12 && dist(last, side.curve.end()) < 1e-12);
                    for w in edges.windows(2) {
                        assert_eq!(w[0].nodes[1], w[1].nodes[0]);
                    }
                    let chord: f64 = edges
                        .iter()
                        .map(|e| dist(mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]]))
                        .sum();
                    assert!((chord - side.curve.length()).abs() < h * h, "{name} side {k}");
                    for e in &edges {
                        assert!(on_circle_error(&mesh, side, e) < 1e-12, "{name} side {k}");
                        if let SideKind::Mirror { normal, offset } = side.kind {
                            for &n in &e.nodes {
                                let x = mesh.nodes[n];
                                assert!((normal[0] * x[0] + normal[1] * x[1] - offset).abs() < 1e-12);
                            }
                        }
                        // Fluid on the left: the opposite vertex of the triangle is left of a→b.
                        let tri = mesh.triangles[e.triangle];
                        let opp = mesh.nodes[tri[(e.local_edge + 2) % 3]];
                        assert!(area2([mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]], opp]) > 0.0);
                    }
                    // The midpoint of a boundary edge is halfway along the side between its ends.
                    for e in &edges {
                        let s = e.nodes.map(|n| side.curve.project(mesh.nodes[n]).0);
                        assert!((s[2] - 0.5 * (s[0] + s[1])).abs() < 1e-12);
                    }
                }
                // Every edge used by one triangle only is a boundary edge, and vice versa.
                let mut count = std::collections::HashMap::new();
                for tri in &mesh.triangles {
                    for k in 3..6 {
                        *count.entry(tri[k]).or_insert(0) += 1;
                    }
                }
                let single = count.values().filter(|&&c| c == 1).count();
                assert_eq!(single, mesh.boundary_edges.len(), "{name}");
                assert!(count.values().all(|&c| c <= 2));
                assert_eq!(mesh.sides, dom.sides.iter().map(|s| s.kind).collect::<Vec<_>>());
                assert_eq!(mesh.bubbles, dom.bubbles);
            }
        }
    }

    fn dist(a: Point, b: Point) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    fn mean_edge(mesh: &Mesh) -> f64 {
        let mut sum = 0.0;
        for t in 0..mesh.triangles.len() {
            let p = mesh.corner_points(t);
            sum += dist(p[0], p[1]) + dist(p[1], p[2]) + dist(p[2], p[0]);
        }
        sum / (3 * mesh.triangles.len()) as f64
    }

    /// Signed area between each arc and its chords: exact area = straight area + this.
    fn circular_segments(mesh: &Mesh, dom: &Domain) -> f64 {
        let mut total = 0.0;
        for e in &mesh.boundary_edges {
            if let Curve::Arc { radius, from, to, .. } = dom.sides[e.side].curve {
                let theta = 2.0 * (0.5 * dist(mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]]) / radius).asin();
                // Counter-clockwise about the centre: the fluid is inside the circle.
                total += (to - from).signum() * 0.5 * radius * radius * (theta - theta.sin());
            }
        }
        total
    }

    #[test]
    fn p2_area_converges_at_least_like_h3_and_straight_area_like_h2() {
        for (name, dom) in domains() {
            let exact = dom.fluid_area();
            let mut errs = Vec::new();
            for h in [0.1, 0.05, 0.025] {
                let mesh = mesh_domain(&dom, &MeshOptions::with_h(h), None).unwrap();
                let straight = straight_area(&mesh);
                let e1 = (straight - exact).abs();
                let e2 = (p2_area(&mesh) - exact).abs();
                eprintln!("{name}: h = {h}: straight area error {e1:.3e}, P2 area error {e2:.3e}");
                // The straight triangles tile the chord polygon exactly.
                assert!(
                    (straight + circular_segments(&mesh, &dom) - exact).abs() < 1e-12,
                    "{name}"
                );
                errs.push((e1, e2));
            }
            for w in errs.windows(2) {
                let (r1, r2) = (w[0].0 / w[1].0, w[0].1 / w[1].1);
                eprintln!("{name}: error ratios straight {r1:.2}, P2 {r2:.2}");
                // In the annulus the inner and outer chord errors have opposite signs and cancel.
                if name != "annulus" {
                    assert!(r1 > 3.0 && r1 < 6.0, "{name}: straight-area error ratio {r1}");
                }
                assert!(r2 > 8.0, "{name}: P2-area error ratio {r2}");
            }
            assert!(errs[2].1 < 2e-9, "{name}: P2 area error {}", errs[2].1);
        }
    }

    #[test]
    fn size_field_refines_a_disc_and_the_bubble_surface() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let (h_max, h_small, r0) = (0.2, 0.025, 0.2);
        for centre in [[1.2, 0.5], [3.0 - 0.5f64.sqrt(), 0.5f64.sqrt()]] {
            // The second centre is on bubble 2's surface (radius 1 about (3, 0)).
            let field = move |x: Point| if dist(x, centre) < r0 { h_small } else { f64::INFINITY };
            let (mesh, stats) = build_stats(&dom, &MeshOptions::with_h(h_max), Some(&field));
            let uniform = mesh_domain(&dom, &MeshOptions::with_h(h_max), None).unwrap();
            let inside = |m: &Mesh| {
                (0..m.triangles.len())
                    .filter(|&t| m.corner_points(t).iter().all(|&p| dist(p, centre) < r0))
                    .collect::<Vec<_>>()
            };
            let (fine, coarse) = (inside(&mesh), inside(&uniform));
            let longest = fine
                .iter()
                .map(|&t| {
                    let p = mesh.corner_points(t);
                    dist(p[0], p[1]).max(dist(p[1], p[2])).max(dist(p[2], p[0]))
                })
                .fold(0.0, f64::max);
            let q = quality(&mesh);
            eprintln!(
                "disc at {centre:?}: {} triangles inside (uniform: {}), longest edge there {longest:.4} \
                 (h_small {h_small}), {} rounds, {} oversize left, min angle {:.2}, {} triangles total",
                fine.len(),
                coarse.len(),
                stats.size_rounds,
                stats.oversize_left,
                q.min_angle_deg,
                mesh.triangles.len()
            );
            // The disc area over the equilateral area of h_small, halved for the part outside
            // the fluid when the disc is on the bubble.
            assert!(fine.len() > 20 * coarse.len().max(1));
            assert!(longest <= 1.5 * h_small, "longest edge {longest}");
            assert!(q.min_angle_deg > 24.0);
            // Away from the disc the mesh stays coarse.
            assert!(mesh.triangles.len() < 4 * uniform.triangles.len() + 2 * fine.len());
            for e in &mesh.boundary_edges {
                let (a, b) = (mesh.nodes[e.nodes[0]], mesh.nodes[e.nodes[1]]);
                if dist(a, centre) < r0 && dist(b, centre) < r0 {
                    assert!(dist(a, b) <= 1.5 * h_small);
                }
                assert!(on_circle_error(&mesh, &dom.sides[e.side], e) < 1e-12);
            }
        }
    }

    #[test]
    fn meshing_is_deterministic() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::OneLargeTwoSmall, 3.0));
        let field = |x: Point| 0.02 + 0.2 * dist(x, [0.0, 0.0]);
        let opts = MeshOptions::with_h(0.1);
        let a = mesh_domain(&dom, &opts, Some(&field)).unwrap();
        let b = mesh_domain(&dom, &opts, Some(&field)).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn budget_errors_name_the_stage() {
        let dom = Domain::monodisperse_cell(3.0, 1.0);
        let stage = |opts: &MeshOptions, size: Option<SizeField>| match mesh_domain(&dom, opts, size) {
            Err(MeshError::BudgetExceeded {
                stage, max_vertices, ..
            }) => {
                assert_eq!(max_vertices, opts.max_vertices);
                stage
            }
            other => panic!("expected a budget error, got {other:?}"),
        };
        let budget = |n: usize, h: f64| MeshOptions {
            max_vertices: n,
            ..MeshOptions::with_h(h)
        };
        // The arc (length π/6) alone needs 11 points at h = 0.05.
        assert_eq!(stage(&budget(10, 0.05), None), "boundary discretisation");
        let err = mesh_domain(&dom, &budget(10, 0.05), None).unwrap_err();
        assert!(err.to_string().contains("max_vertices = 10"), "{err}");
        // A size field of 1e-6 everywhere: caught while marching along the arc.
        let tiny = |_: Point| 1e-6;
        assert_eq!(stage(&budget(100_000, 0.1), Some(&tiny)), "boundary discretisation");
        // spade runs out during the first refinement: refinement_complete == false is an error.
        assert_eq!(stage(&budget(50, 0.05), None), "refinement");
        // A small disc of h = 1e-4 in the interior needs ~10^6 vertices.
        let disc = |x: Point| {
            if dist(x, [1.2, 0.3]) < 0.05 {
                1e-4
            } else {
                f64::INFINITY
            }
        };
        assert_eq!(stage(&budget(20_000, 0.1), Some(&disc)), "size-field refinement");
        // The same domain meshes within a sufficient budget.
        let n = mesh_domain(&dom, &MeshOptions::with_h(0.05), None).unwrap().n_vertices;
        assert!(mesh_domain(&dom, &budget(n + 50, 0.05), None).is_ok());
    }

    #[test]
    fn invalid_options_and_inputs_are_reported() {
        let dom = Domain::monodisperse_cell(3.0, 1.0);
        for (opts, field) in [
            (MeshOptions::with_h(0.0), "h_max"),
            (MeshOptions::with_h(-1.0), "h_max"),
            (MeshOptions::with_h(f64::NAN), "h_max"),
            (MeshOptions::with_h(f64::INFINITY), "h_max"),
            (
                MeshOptions {
                    min_angle_deg: 0.0,
                    ..Default::default()
                },
                "min_angle_deg",
            ),
            (
                MeshOptions {
                    min_angle_deg: 34.0,
                    ..Default::default()
                },
                "min_angle_deg",
            ),
            (
                MeshOptions {
                    min_angle_deg: f64::NAN,
                    ..Default::default()
                },
                "min_angle_deg",
            ),
            (
                MeshOptions {
                    max_vertices: 0,
                    ..Default::default()
                },
                "max_vertices",
            ),
        ] {
            let err = mesh_domain(&dom, &opts, None).unwrap_err();
            match &err {
                MeshError::InvalidOption { field: f, .. } => assert_eq!(*f, field),
                other => panic!("expected InvalidOption for {field}, got {other:?}"),
            }
            assert!(err.to_string().contains(field), "{err}");
        }
        assert!(MeshOptions::default().validate().is_ok());
        assert!(
            MeshOptions {
                min_angle_deg: 33.0,
                ..Default::default()
            }
            .validate()
            .is_ok()
        );

        let bad = |_: Point| -1.0;
        let err = mesh_domain(&dom, &MeshOptions::default(), Some(&bad)).unwrap_err();
        assert!(matches!(err, MeshError::InvalidSizeField { .. }), "{err}");
        let mut open = dom.clone();
        open.sides.pop();
        assert!(matches!(
            mesh_domain(&open, &MeshOptions::default(), None),
            Err(MeshError::InvalidDomain(_))
        ));
    }

    #[test]
    fn self_crossing_loop_is_rejected() {
        // A bow tie has zero signed area; a loop with a spike crossing back has positive area.
        let l = |from: Point, to: Point| Side {
            curve: Curve::Line { from, to },
            kind: SideKind::Free,
        };
        let dom = Domain {
            sides: vec![
                l([0.0, 0.0], [2.0, 0.0]),
                l([2.0, 0.0], [2.0, 2.0]),
                l([2.0, 2.0], [1.0, -1.0]),
                l([1.0, -1.0], [0.0, 2.0]),
                l([0.0, 2.0], [0.0, 0.0]),
            ],
            bubbles: vec![],
            cell_area: 4.0,
        };
        assert!(dom.validate().is_ok());
        let err = mesh_domain(&dom, &MeshOptions::with_h(0.5), None).unwrap_err();
        assert!(matches!(err, MeshError::InvalidDomain(_)), "{err}");
    }

    #[test]
    fn timing_and_counts_on_the_hex_cell() {
        let dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        for h in [0.05, 0.02, 0.01] {
            let t = Instant::now();
            let mesh = mesh_domain(&dom, &MeshOptions::with_h(h), None).unwrap();
            let dt = t.elapsed();
            let q = quality(&mesh);
            eprintln!(
                "hex 2L1S h = {h}: {} vertices, {} nodes, {} triangles, min angle {:.2}°, max angle {:.2}°, \
                 max aspect {:.3}, {:.1} ms",
                q.n_vertices,
                q.n_nodes,
                q.n_triangles,
                q.min_angle_deg,
                q.max_angle_deg,
                q.max_aspect_ratio,
                dt.as_secs_f64() * 1e3
            );
            // Euler: V − E + F = 1 for a disc; with P2 nodes, E = n_nodes − n_vertices.
            let edges = q.n_nodes - q.n_vertices;
            assert_eq!(q.n_vertices as i64 - edges as i64 + q.n_triangles as i64, 1);
            // Triangle count near area / (equilateral area of the mean edge).
            let hm = mean_edge(&mesh);
            let expected = dom.fluid_area() / (0.25 * 3f64.sqrt() * hm * hm);
            let ratio = q.n_triangles as f64 / expected;
            assert!(ratio > 0.7 && ratio < 1.6, "{ratio}");
            let _ = triangle_angles(mesh.corner_points(0));
        }
    }

    #[test]
    fn chain_sides_mesh_with_even_vertices_on_the_chain() {
        // The hex cell with its arcs replaced by chains through points of the circles that
        // bunch up towards the start (node angles quadratic in the index): pieces from a
        // tiny one to one 2n − 1 times longer.
        let mut dom = Domain::hex_cell(&HexCell::paper(Configuration::TwoLargeOneSmall, 3.0));
        let exact = dom.fluid_area();
        for side in dom.sides.iter_mut() {
            if let Curve::Arc {
                centre,
                radius,
                from,
                to,
            } = side.curve
            {
                let n = 24;
                let points = (0..=n)
                    .map(|i| {
                        let t = from + (to - from) * (i as f64 / n as f64).powi(2);
                        [centre[0] + radius * t.cos(), centre[1] + radius * t.sin()]
                    })
                    .collect();
                side.curve = Curve::chain(points).unwrap();
            }
        }
        dom.validate().unwrap();
        assert!((dom.fluid_area() - exact).abs() < 1e-5);
        let h = 0.05;
        let t = Instant::now();
        let mesh = mesh_domain(&dom, &MeshOptions::with_h(h), None).unwrap();
        let dt = t.elapsed();
        let q = quality(&mesh);
        assert!(q.min_angle_deg > 24.0, "{}", q.min_angle_deg);
        assert!(q.max_edge_length <= SIZE_TOLERANCE * h + 1e-12);
        // The discrete boundary follows the chains, so the P2 area is the chain domain's
        // up to the re-interpolation error.
        assert!(
            (p2_area(&mesh) - dom.fluid_area()).abs() < 1e-6,
            "{:e}",
            p2_area(&mesh) - dom.fluid_area()
        );
        let mut spacing = (f64::INFINITY, 0.0f64);
        for (k, side) in dom.sides.iter().enumerate() {
            let Curve::Chain(chain) = &side.curve else { continue };
            for e in mesh.edges_on_side(k) {
                let x = e.nodes.map(|n| mesh.nodes[n]);
                let s = x.map(|p| chain.project(p));
                for j in 0..3 {
                    assert!(
                        dist(s[j].1, x[j]) < 1e-12,
                        "side {k}: node off the chain by {:e}",
                        dist(s[j].1, x[j])
                    );
                }
                // The midpoint halfway in arc length.
                assert!((s[2].0 - 0.5 * (s[0].0 + s[1].0)).abs() < 1e-12);
                let l = dist(x[0], x[1]);
                spacing = (spacing.0.min(l), spacing.1.max(l));
            }
        }
        eprintln!(
            "chain sides: {} vertices in {:.1} ms, min angle {:.2}°, boundary edges on the chains from {:.4} to {:.4} \
             (h = {h}; the input chain pieces range over a factor 47)",
            mesh.n_vertices,
            dt.as_secs_f64() * 1e3,
            q.min_angle_deg,
            spacing.0,
            spacing.1
        );
        // Even in arc length, whatever the spacing of the chain's own nodes (spade halves
        // some boundary edges, as on arcs).
        assert!(spacing.0 > 0.4 * h && spacing.1 <= SIZE_TOLERANCE * h);
    }

    #[test]
    fn straight_stretches_of_chains_are_single_segments() {
        // A triangle whose slanted side is a chain of collinear points (a flat film): meshed
        // with a graded size field, it must keep the angle bound, as a straight side does.
        let (a, b) = ([1.0, 0.3], [0.2, 1.0]);
        let n = 37;
        let points: Vec<Point> = (0..=2 * n)
            .map(|i| {
                let t = i as f64 / (2 * n) as f64;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            })
            .collect();
        let side = |curve: Curve| Side {
            curve,
            kind: SideKind::Free,
        };
        let line = |from: Point, to: Point| side(Curve::Line { from, to });
        let chain = Curve::chain(points).unwrap();
        let dom = Domain {
            sides: vec![line([0.0, 0.0], a), side(chain.clone()), line(b, [0.0, 0.0])],
            bubbles: vec![],
            cell_area: 0.0,
        };
        let mut straight = dom.clone();
        straight.sides[1] = line(a, b);
        for h in [0.02, 0.005] {
            let field = move |x: Point| h * (1.0 + 4.0 * (x[0] - 0.3).abs());
            let opts = MeshOptions::with_h(4.0 * h);
            let mesh = mesh_domain(&dom, &opts, Some(&field)).unwrap();
            let reference = mesh_domain(&straight, &opts, Some(&field)).unwrap();
            let (q, r) = (quality(&mesh), quality(&reference));
            eprintln!(
                "flat chain, h = {h}: {} vertices, min angle {:.2}° (as a straight side: {} vertices, {:.2}°)",
                q.n_vertices, q.min_angle_deg, r.n_vertices, r.min_angle_deg
            );
            assert!(q.min_angle_deg > 24.0, "{}", q.min_angle_deg);
            for e in mesh.edges_on_side(1) {
                for &n in &e.nodes {
                    assert!(dist(chain.project(mesh.nodes[n]).1, mesh.nodes[n]) < 1e-12);
                }
            }
        }
        // The merge keeps curved chains as they are.
        let curved = Chain::new(vec![[1.0, 0.0], [0.8, 0.6], [0.0, 1.0]]).unwrap();
        let params: Vec<f64> = (0..8).map(|i| i as f64 / 8.0).collect();
        assert_eq!(merge_collinear(&curved, params.clone()), params);
    }
}
