//! Surface-graded tetrahedralisation of the bundled spleen: a geodesic
//! capsule grid, a transition shell and a coned core, mapped by the shape.

use std::collections::HashMap;

use crate::math::{add, norm, scale, sub, tet_volume_of, V3};

use super::check::bounding_box;
use super::shape::{icosahedron, spleen_point};
use super::tet_mesh::{boundary_faces, TetMesh};
use super::OrganError;

/// Common denominator of the geodesic-grid weights: every grid frequency
/// used must divide it, so that one point of space has one key whatever the
/// frequency of the grid it belongs to.
const GRID_DENOMINATOR: usize = 120;

/// A point of a geodesic grid on the icosahedron, as integer barycentric
/// weights (summing to [`GRID_DENOMINATOR`]) on icosahedron corners, sorted
/// by corner: the same point on two faces or two frequencies has one key.
type GridKey = [(usize, usize); 3];

fn grid_key(corners: [usize; 3], weights: [usize; 3], frequency: usize) -> GridKey {
    let scale = GRID_DENOMINATOR / frequency;
    let mut key = [(usize::MAX, 0); 3];
    for (k, (&c, &w)) in corners.iter().zip(&weights).enumerate() {
        key[k] = if w == 0 { (usize::MAX, 0) } else { (c, w * scale) };
    }
    key.sort_unstable();
    key
}

/// One shell of the graded mesh: a geodesic grid of `frequency` on the
/// sphere of radius `radius` (ball coordinates).
struct Shell {
    frequency: usize,
    radius: f64,
}

/// Nodes of the ball mesh being built: ball-space positions, one per (shell,
/// grid point).
struct BallNodes {
    positions: Vec<V3>,
    index: HashMap<(usize, GridKey), usize>,
}

impl BallNodes {
    /// The node of shell number `index` at grid point `(i, j)` of the
    /// shell's frequency `f` on face `corners` (weights `(f − i − j, i, j)`
    /// on the face's corners).
    fn node(&mut self, index: usize, shell: &Shell, ico: &[V3], corners: [usize; 3], (i, j): (usize, usize)) -> usize {
        let (f, radius) = (shell.frequency, shell.radius);
        let key = grid_key(corners, [f - i - j, i, j], f);
        *self.index.entry((index, key)).or_insert_with(|| {
            let (a, b, c) = (ico[corners[0]], ico[corners[1]], ico[corners[2]]);
            let (wa, wb, wc) = ((f - i - j) as f64, i as f64, j as f64);
            let p = scale(add(add(scale(a, wa), scale(b, wb)), scale(c, wc)), 1.0 / f as f64);
            self.positions.push(scale(p, radius / norm(p)));
            self.positions.len() - 1
        })
    }
}

/// The triangles of the frequency-`f` grid on one face, as `(i, j)` index
/// triples, wound like the face.
fn grid_triangles(f: usize) -> Vec<[(usize, usize); 3]> {
    let mut out = Vec::with_capacity(f * f);
    for i in 0..f {
        for j in 0..f - i {
            out.push([(i, j), (i + 1, j), (i, j + 1)]);
            if i + j + 2 <= f {
                out.push([(i + 1, j), (i + 1, j + 1), (i, j + 1)]);
            }
        }
    }
    out
}

/// Positively oriented copy of `t` (two nodes swapped if needed); `None`
/// when it is flat.
fn oriented(t: [usize; 4], x: &[V3]) -> Option<[usize; 4]> {
    let v = tet_volume_of(x, t);
    if v > 0.0 {
        Some(t)
    } else if v < 0.0 {
        Some([t[0], t[2], t[1], t[3]])
    } else {
        None
    }
}

/// Frequency of the bundled spleen's capsule grid in [`spleen_tets`]:
/// `10 f² + 2` = 1,002 capsule nodes.
pub const SPLEEN_CAPSULE_FREQUENCY: usize = 10;

/// A tetrahedral mesh of the bundled spleen graded towards its surface:
/// fine at the capsule, coarse inside, conforming throughout.
///
/// Why: on a uniform lattice the capsule resolution costs volume elements
/// cubically (a capsule of 1,000 nodes needs ~8,000 tetrahedra and ~2,000
/// nodes), while the mechanics that must be resolved finely — the capsule
/// membrane and contact — live on the surface. The bundled organ is the
/// image of the unit ball under the smooth bijection of space behind
/// [`generate_spleen`](super::generate_spleen), so a graded mesh of the ball
/// maps to one of the organ:
/// * the capsule is the geodesic grid of `frequency` on the unit sphere
///   (the icosahedron's faces divided `frequency` times; `10 f² + 2` nodes),
///   `frequency` a multiple of 2 dividing 120 (e.g. 10, 12, 20);
/// * below it a shell of half the frequency at radius `1 − 1.6 h` (`h` the
///   capsule's mean edge on the unit sphere): each coarse triangle and the
///   four fine ones above it bound a transition prism, cut into 7 tetrahedra
///   without new nodes (three corner tetrahedra and an octahedron split
///   along its shortest diagonal); the prisms' side faces are cut from the
///   edge midpoint, a rule symmetric in the edge's ends, so neighbours
///   conform;
/// * the core: every triangle of that inner shell coned to the centre.
///
/// The result is mapped by `spleen_point`, centred and scaled as
/// [`generate_spleen`](super::generate_spleen) +
/// [`normalise`](super::normalise) to `longest_extent_mm`, and checked:
/// every tetrahedron positive, the boundary a closed manifold made of the
/// capsule grid. The resulting capsule is finer than a lattice's at equal
/// tetrahedron count; loaded organs keep
/// [`tetrahedralize`](super::tetrahedralize).
pub fn spleen_tets(frequency: usize, longest_extent_mm: f64) -> Result<TetMesh, OrganError> {
    if frequency < 2 || !frequency.is_multiple_of(2) || !GRID_DENOMINATOR.is_multiple_of(frequency) {
        return Err(OrganError::InvalidFrequency { frequency });
    }
    if !(longest_extent_mm.is_finite() && longest_extent_mm > 0.0) {
        return Err(OrganError::InvalidExtent { extent_mm: longest_extent_mm });
    }
    let (ico, faces) = icosahedron();
    let edge = norm(sub(ico[faces[0][0]], ico[faces[0][1]])) / frequency as f64;
    let shells = [Shell { frequency, radius: 1.0 }, Shell { frequency: frequency / 2, radius: 1.0 - 1.6 * edge }];
    let mut nodes = BallNodes { positions: vec![], index: HashMap::new() };
    let mut tets = vec![];
    // Transition prisms between shell 0 (fine) and shell 1 (coarse).
    let g = shells[1].frequency;
    for &face in &faces {
        for tri in grid_triangles(g) {
            let coarse = tri.map(|ij| nodes.node(1, &shells[1], &ico, face, ij));
            let fine = |nodes: &mut BallNodes, ij: (usize, usize)| nodes.node(0, &shells[0], &ico, face, ij);
            let [ta, tb, tc] = tri.map(|(i, j)| (2 * i, 2 * j));
            let mid = |p: (usize, usize), q: (usize, usize)| ((p.0 + q.0) / 2, (p.1 + q.1) / 2);
            let (a, b, c) = (fine(&mut nodes, ta), fine(&mut nodes, tb), fine(&mut nodes, tc));
            let (p, q, s) =
                (fine(&mut nodes, mid(ta, tb)), fine(&mut nodes, mid(tb, tc)), fine(&mut nodes, mid(tc, ta)));
            let [ca, cb, cc] = coarse;
            tets.extend([[a, p, s, ca], [b, q, p, cb], [c, s, q, cc]]);
            // The octahedron p q s / A B C, split along its shortest diagonal.
            let x = &nodes.positions;
            let diagonals = [(p, cc, [q, s, ca, cb]), (q, ca, [s, p, cb, cc]), (s, cb, [p, q, cc, ca])];
            let (u, v, ring) = diagonals
                .into_iter()
                .min_by(|d, e| norm(sub(x[d.0], x[d.1])).total_cmp(&norm(sub(x[e.0], x[e.1]))))
                .expect("three diagonals");
            for k in 0..4 {
                tets.push([u, v, ring[k], ring[(k + 1) % 4]]);
            }
        }
    }
    // The core: the inner shell's triangles coned to the centre.
    let centre = nodes.positions.len();
    nodes.positions.push([0.0; 3]);
    for &face in &faces {
        for tri in grid_triangles(g) {
            let [a, b, c] = tri.map(|ij| nodes.node(1, &shells[1], &ico, face, ij));
            tets.push([a, b, c, centre]);
        }
    }
    // Into the organ.
    let mut x: Vec<V3> = nodes.positions.iter().map(|&p| spleen_point(p)).collect();
    let outer: Vec<usize> = nodes.index.iter().filter(|(k, _)| k.0 == 0).map(|(_, &n)| n).collect();
    let (lo, hi) = bounding_box(outer.iter().map(|&n| x[n])).expect("capsule nodes");
    let centre_mm: V3 = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let factor = longest_extent_mm / extent;
    for p in &mut x {
        *p = scale(sub(*p, centre_mm), factor);
    }
    // Orientation is decided in the ball, where the construction is valid;
    // the map must keep every tetrahedron positive (else it folded one).
    let ball = &nodes.positions;
    let tets = tets
        .into_iter()
        .map(|t| {
            oriented(t, ball).filter(|&t| tet_volume_of(&x, t) > 0.0).ok_or(OrganError::FlatTetrahedron { tet: t })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let boundary = boundary_faces(&tets);
    Ok(TetMesh { vertices: x, tets, boundary })
}
