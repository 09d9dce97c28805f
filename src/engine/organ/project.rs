//! Moving the refined capsule's new nodes onto the surface without
//! inverting a tetrahedron, folding a capsule triangle or letting two
//! capsule triangles cross.

use std::collections::HashMap;

use crate::math::{cross, dot, lerp, norm, sub, tet_volume_of, V3};

use super::inside::SurfaceGrid;
use super::intersect::edges_cross;
use super::tet_mesh::TetMesh;

/// Fractions of the way to the closest surface point tried in turn for a
/// node; the first that passes every guard of [`project_new_capsule_nodes`]
/// is taken.
const PROJECTION_STEPS: [f64; 5] = [1.0, 0.75, 0.5, 0.25, 0.1];

/// Sweeps over the nodes still short of the surface: a node stopped by a
/// neighbour's old position may finish its move once the neighbour moved.
const PROJECTION_SWEEPS: usize = 4;

/// A tetrahedron round a moved node keeps at least this fraction of the
/// volume it had before the projection.
const KEPT_VOLUME_FRACTION: f64 = 1.0 / 3.0;

/// Step 4 of [`graded_tets`](super::graded_tets): the new capsule nodes
/// (numbered from `first_new`) towards their closest surface point.
///
/// Why the guards: the new nodes are midpoints of the fitted lattice's
/// boundary edges, and where the organ is thinner than the lattice spacing
/// (the male HuBMAP spleen's thin pole, 6–8 mm thick under a 9–12 mm
/// spacing) or notched (a crease of its border), an edge chord cuts across
/// the rim or notch and its midpoint's closest surface point lies sideways,
/// up to a third of a spacing along the capsule rather than across it.
/// Moved there unguarded, the small triangles round it slide over their
/// neighbours: every tetrahedron stays positive, but 14 pairs of capsule
/// triangles crossed on that spleen. So a node moves by the largest of
/// [`PROJECTION_STEPS`] of the way that
/// * keeps every tetrahedron round it at [`KEPT_VOLUME_FRACTION`] of its
///   volume before the projection or more,
/// * turns none of its capsule triangles over (the normal keeps a positive
///   component along its direction before the projection), and
/// * adds no crossing between its capsule triangles and other capsule
///   triangles sharing no edge with them (an edge of one strictly through
///   the other, the test of [`check_surface`](super::check_surface),
///   applied also to triangles that share one vertex): where there is none
///   none is made, and one already there may be undone but not multiplied;
///
/// in up to [`PROJECTION_SWEEPS`] sweeps, each from the node's current
/// position (aiming at the closest point of where a partial move left it).
/// On the reference spleens the capsule is free of crossings before the
/// projection (the 1-to-4 division of a lattice boundary that has none:
/// measured, not guaranteed), so it is free of them after. Where a guard
/// stops a node short, the capsule stays between the chord and the
/// surface, off the surface by at most the chord's sag.
pub(super) fn project_new_capsule_nodes(mesh: &mut TetMesh, first_new: usize, grid: &SurfaceGrid<'_>) {
    let n_nodes = mesh.vertices.len();
    let mut on_capsule = vec![false; n_nodes];
    mesh.boundary.iter().flatten().for_each(|&n| on_capsule[n] = true);
    let mut round: Vec<Vec<usize>> = vec![vec![]; n_nodes];
    for (k, t) in mesh.tets.iter().enumerate() {
        t.iter().filter(|&&n| n >= first_new && on_capsule[n]).for_each(|&n| round[n].push(k));
    }
    let mut fan: Vec<Vec<usize>> = vec![vec![]; n_nodes];
    for (f, t) in mesh.boundary.iter().enumerate() {
        t.iter().filter(|&&n| n >= first_new).for_each(|&n| fan[n].push(f));
    }
    let rest: Vec<f64> = mesh.tets.iter().map(|&t| tet_volume_of(&mesh.vertices, t)).collect();
    let rest_normal: Vec<V3> = mesh.boundary.iter().map(|&t| normal(&mesh.vertices, t)).collect();
    let mut bins = TriangleBins::new(&mesh.vertices, &mesh.boundary);
    let moving: Vec<usize> = (first_new..n_nodes).filter(|&n| on_capsule[n]).collect();
    let mut targets: Vec<V3> = moving.iter().map(|&n| grid.closest(mesh.vertices[n]).0).collect();
    for _ in 0..PROJECTION_SWEEPS {
        let mut any = false;
        for (k, &n) in moving.iter().enumerate() {
            let old = mesh.vertices[n];
            if old == targets[k] {
                continue;
            }
            let crossing = fan_crossings(&mesh.vertices, &mesh.boundary, &fan[n], &bins);
            let allowed = PROJECTION_STEPS.iter().map(|&s| lerp(old, targets[k], s)).find(|&q| {
                mesh.vertices[n] = q;
                let kept = round[n]
                    .iter()
                    .all(|&t| tet_volume_of(&mesh.vertices, mesh.tets[t]) >= KEPT_VOLUME_FRACTION * rest[t]);
                let upright =
                    fan[n].iter().all(|&f| dot(normal(&mesh.vertices, mesh.boundary[f]), rest_normal[f]) > 0.0);
                kept && upright && fan_crossings(&mesh.vertices, &mesh.boundary, &fan[n], &bins) <= crossing
            });
            mesh.vertices[n] = old;
            if let Some(q) = allowed {
                mesh.vertices[n] = q;
                bins.rebin(&mesh.vertices, &mesh.boundary, &fan[n]);
                any = true;
            }
        }
        if !any {
            break;
        }
        // A partial move leaves a new closest point to aim at.
        for (k, &n) in moving.iter().enumerate() {
            if mesh.vertices[n] != targets[k] {
                targets[k] = grid.closest(mesh.vertices[n]).0;
            }
        }
    }
}

/// Crossing pairs of a triangle of `fan` (the capsule triangles round one
/// node) and another capsule triangle sharing no edge with it: the others
/// found on `bins`, the fan's own members (whose binning is stale while the
/// node is being moved) tested against each other directly.
fn fan_crossings(x: &[V3], triangles: &[[usize; 3]], fan: &[usize], bins: &TriangleBins) -> usize {
    let outside: usize = fan.iter().map(|&f| bins.crossings(x, triangles, f, fan)).sum();
    let within = fan
        .iter()
        .enumerate()
        .flat_map(|(i, &f)| fan[i + 1..].iter().map(move |&g| (f, g)))
        .filter(|&(f, g)| cross_without_edge(x, triangles[f], triangles[g]))
        .count();
    outside + within
}

/// Whether triangles `t` and `u`, sharing no edge, cross (an edge of one
/// strictly through the other); `false` for triangles sharing an edge.
fn cross_without_edge(x: &[V3], t: [usize; 3], u: [usize; 3]) -> bool {
    if u.iter().filter(|n| t.contains(n)).count() >= 2 {
        return false;
    }
    let (p, q) = (t.map(|n| x[n]), u.map(|n| x[n]));
    edges_cross(p, q) || edges_cross(q, p)
}

/// Normal of triangle `t` (not normalised).
fn normal(x: &[V3], t: [usize; 3]) -> V3 {
    cross(sub(x[t[1]], x[t[0]]), sub(x[t[2]], x[t[0]]))
}

/// The capsule triangles on a uniform grid of boxes, re-binned as their
/// nodes move, for finding the triangles a moved one may cross.
struct TriangleBins {
    cell: f64,
    bins: HashMap<[i64; 3], Vec<usize>>,
    /// The cell range each triangle is binned in.
    range: Vec<([i64; 3], [i64; 3])>,
}

impl TriangleBins {
    fn new(x: &[V3], triangles: &[[usize; 3]]) -> Self {
        let edges: f64 = triangles.iter().map(|t| norm(sub(x[t[1]], x[t[0]]))).sum();
        let cell = (2.0 * edges / triangles.len().max(1) as f64).max(f64::MIN_POSITIVE);
        let mut bins = TriangleBins { cell, bins: HashMap::new(), range: Vec::with_capacity(triangles.len()) };
        for (f, &t) in triangles.iter().enumerate() {
            let r = bins.cells(x, t);
            bins.range.push(r);
            bins.each_cell(r, |bins, c| bins.entry(c).or_default().push(f));
        }
        bins
    }

    fn cells(&self, x: &[V3], t: [usize; 3]) -> ([i64; 3], [i64; 3]) {
        let key = |a: usize, pick: fn(f64, f64) -> f64| {
            (t.iter().map(|&n| x[n][a]).reduce(pick).expect("three corners") / self.cell).floor() as i64
        };
        ([key(0, f64::min), key(1, f64::min), key(2, f64::min)], [key(0, f64::max), key(1, f64::max), key(2, f64::max)])
    }

    fn each_cell(
        &mut self,
        (lo, hi): ([i64; 3], [i64; 3]),
        mut f: impl FnMut(&mut HashMap<[i64; 3], Vec<usize>>, [i64; 3]),
    ) {
        for cx in lo[0]..=hi[0] {
            for cy in lo[1]..=hi[1] {
                for cz in lo[2]..=hi[2] {
                    f(&mut self.bins, [cx, cy, cz]);
                }
            }
        }
    }

    /// Re-bins triangles `moved` after their nodes moved.
    fn rebin(&mut self, x: &[V3], triangles: &[[usize; 3]], moved: &[usize]) {
        for &f in moved {
            let old = self.range[f];
            self.each_cell(old, |bins, c| {
                if let Some(members) = bins.get_mut(&c) {
                    members.retain(|&g| g != f);
                }
            });
            let new = self.cells(x, triangles[f]);
            self.range[f] = new;
            self.each_cell(new, |bins, c| bins.entry(c).or_default().push(f));
        }
    }

    /// The capsule triangles outside `skip` that triangle `f`, at the
    /// positions `x`, crosses, sharing no edge with it (the cells are
    /// searched at `f`'s current box; the others' binning is current).
    fn crossings(&self, x: &[V3], triangles: &[[usize; 3]], f: usize, skip: &[usize]) -> usize {
        let t = triangles[f];
        let (lo, hi) = self.cells(x, t);
        let mut found: Vec<usize> = Vec::new();
        for cx in lo[0]..=hi[0] {
            for cy in lo[1]..=hi[1] {
                for cz in lo[2]..=hi[2] {
                    let Some(members) = self.bins.get(&[cx, cy, cz]) else { continue };
                    found.extend(
                        members
                            .iter()
                            .filter(|&&g| !skip.contains(&g) && !found.contains(&g))
                            .filter(|&&g| cross_without_edge(x, t, triangles[g]))
                            .collect::<Vec<_>>(),
                    );
                }
            }
        }
        found.len()
    }
}
