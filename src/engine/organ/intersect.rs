//! Self-intersection of a surface: pairs of triangles that cross, found on
//! a uniform grid of triangle boxes.

use std::collections::{HashMap, HashSet};

use crate::engine::mesh::TriMesh;
use crate::math::{cross, dot, norm, sub, V3};

/// Pairs of triangles (sharing no vertex) of which an edge of one passes
/// through the interior of the other, lowest pair first; at most `limit`.
///
/// Two triangles in general position intersect exactly when an edge of one
/// crosses the other (Möller, J. Graphics Tools 2 (1997) 25, reduced to its
/// edge–triangle tests), so this finds every crossing but coplanar overlaps
/// and crossings of triangles that share a vertex (a fold at one vertex).
/// Candidates come from a grid of cells twice the mean edge long: each
/// triangle is tested against the others in the cells its box overlaps.
pub(super) fn self_intersections(mesh: &TriMesh, limit: usize) -> Vec<[usize; 2]> {
    let x = &mesh.vertices;
    let tris = &mesh.triangles;
    let edge_sum: f64 = tris.iter().map(|t| norm(sub(x[t[1]], x[t[0]]))).sum();
    let cell = 2.0 * edge_sum / tris.len().max(1) as f64;
    if !(cell.is_finite() && cell > 0.0) {
        return vec![];
    }
    let key = |p: V3| p.map(|c| (c / cell).floor() as i64);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        let (lo, hi) = bounds(t.map(|n| x[n]));
        let (a, b) = (key(lo), key(hi));
        for cx in a[0]..=b[0] {
            for cy in a[1]..=b[1] {
                for cz in a[2]..=b[2] {
                    grid.entry([cx, cy, cz]).or_default().push(i);
                }
            }
        }
    }
    let mut found: HashSet<[usize; 2]> = HashSet::new();
    let mut cells: Vec<&Vec<usize>> = grid.values().collect();
    cells.sort_unstable_by_key(|c| c[0]);
    for members in cells {
        for (k, &i) in members.iter().enumerate() {
            for &j in &members[k + 1..] {
                let pair = [i.min(j), i.max(j)];
                if found.contains(&pair) || tris[i].iter().any(|n| tris[j].contains(n)) {
                    continue;
                }
                let (p, q) = (tris[i].map(|n| x[n]), tris[j].map(|n| x[n]));
                if edges_cross(p, q) || edges_cross(q, p) {
                    found.insert(pair);
                    if found.len() >= limit {
                        break;
                    }
                }
            }
        }
    }
    let mut out: Vec<[usize; 2]> = found.into_iter().collect();
    out.sort_unstable();
    out
}

fn bounds(p: [V3; 3]) -> (V3, V3) {
    let lo = std::array::from_fn(|a| p[0][a].min(p[1][a]).min(p[2][a]));
    let hi = std::array::from_fn(|a| p[0][a].max(p[1][a]).max(p[2][a]));
    (lo, hi)
}

/// Whether an edge of triangle `p` passes strictly through triangle `q`.
pub(super) fn edges_cross(p: [V3; 3], q: [V3; 3]) -> bool {
    let n = cross(sub(q[1], q[0]), sub(q[2], q[0]));
    let scale = norm(n);
    if scale == 0.0 {
        return false;
    }
    (0..3).any(|k| {
        let (a, b) = (p[k], p[(k + 1) % 3]);
        let (da, db) = (dot(n, sub(a, q[0])), dot(n, sub(b, q[0])));
        if da * db >= 0.0 {
            return false;
        }
        let t = da / (da - db);
        let hit: V3 = std::array::from_fn(|i| a[i] + t * (b[i] - a[i]));
        // Strictly inside: the hit is on the inner side of all three edges.
        (0..3).all(|e| dot(n, cross(sub(q[(e + 1) % 3], q[e]), sub(hit, q[e]))) > 1e-12 * scale * scale)
    })
}
