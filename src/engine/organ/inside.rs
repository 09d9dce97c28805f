//! Spatial queries on a closed surface: winding numbers by exact-tie-free
//! ray crossing, and closest points on a uniform triangle grid.

use crate::engine::mesh::TriMesh;
use crate::math::{add, cross, dot, lerp, norm, scale, sub, V3};

use super::check::bounding_box;

/// Crossings of rays parallel to +x with a closed surface, the triangles
/// binned on a uniform (y, z) grid so a ray tests only its own cell.
///
/// Robustness: a ray through an edge or vertex must cross the surface
/// exactly once there, not zero or two times. Point-in-projected-triangle
/// tests therefore use simulation of simplicity: the ray's (y, z) is treated
/// as displaced by an infinitesimal `(ε, ε²)`, which decides every exact tie
/// the same way for both triangles of a shared edge (each edge's side test is
/// evaluated once, in a canonical vertex order). Crossings carry the sign of
/// the triangle's x-normal, so their sum beyond a point is its winding
/// number: 1 inside an outward-wound surface, 0 outside.
pub(super) struct RayCaster<'a> {
    mesh: &'a TriMesh,
    lo: [f64; 2],
    cell: [f64; 2],
    dims: [usize; 2],
    start: Vec<usize>,
    items: Vec<usize>,
}

/// A surface crossing on a +x ray: its x and +1 (leaving) or −1 (entering).
pub(super) type Crossing = (f64, i32);

impl<'a> RayCaster<'a> {
    pub(super) fn new(mesh: &'a TriMesh) -> Self {
        let (lo3, hi3) =
            bounding_box(mesh.triangles.iter().flatten().map(|&v| mesh.vertices[v])).unwrap_or(([0.0; 3], [0.0; 3]));
        let lo = [lo3[1], lo3[2]];
        let extent = [(hi3[1] - lo3[1]).max(f64::MIN_POSITIVE), (hi3[2] - lo3[2]).max(f64::MIN_POSITIVE)];
        let side = (extent[0] * extent[1] / mesh.triangles.len().max(1) as f64).sqrt();
        let dims = extent.map(|e| ((e / side).ceil() as usize).clamp(1, 2048));
        let cell = [extent[0] / dims[0] as f64, extent[1] / dims[1] as f64];
        let mut caster = RayCaster { mesh, lo, cell, dims, start: Vec::new(), items: Vec::new() };
        let ranges: Vec<[[usize; 2]; 2]> = mesh
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|i| mesh.vertices[i]);
                std::array::from_fn(|a| {
                    let (c0, c1) = (
                        p.iter().map(|q| q[a + 1]).fold(f64::INFINITY, f64::min),
                        p.iter().map(|q| q[a + 1]).fold(f64::NEG_INFINITY, f64::max),
                    );
                    [caster.cell_index(a, c0), caster.cell_index(a, c1)]
                })
            })
            .collect();
        let mut count = vec![0usize; dims[0] * dims[1] + 1];
        for r in &ranges {
            for i in r[0][0]..=r[0][1] {
                for j in r[1][0]..=r[1][1] {
                    count[i * dims[1] + j + 1] += 1;
                }
            }
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0; count[count.len() - 1]];
        for (t, r) in ranges.iter().enumerate() {
            for i in r[0][0]..=r[0][1] {
                for j in r[1][0]..=r[1][1] {
                    let c = i * dims[1] + j;
                    items[fill[c]] = t;
                    fill[c] += 1;
                }
            }
        }
        caster.start = count;
        caster.items = items;
        caster
    }

    /// Grid cell of coordinate `v` along `axis` (0 = y, 1 = z), clamped.
    fn cell_index(&self, axis: usize, v: f64) -> usize {
        let k = ((v - self.lo[axis]) / self.cell[axis]).floor();
        if k.is_nan() || k < 0.0 {
            0
        } else {
            (k as usize).min(self.dims[axis] - 1)
        }
    }

    /// All crossings of the line through `(·, y, z)`, sorted by x.
    pub(super) fn crossings(&self, y: f64, z: f64) -> Vec<Crossing> {
        let c = self.cell_index(0, y) * self.dims[1] + self.cell_index(1, z);
        let mut out: Vec<Crossing> = self.items[self.start[c]..self.start[c + 1]]
            .iter()
            .filter_map(|&t| self.crossing(self.mesh.triangles[t], y, z))
            .collect();
        out.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        out
    }

    fn crossing(&self, t: [usize; 3], y: f64, z: f64) -> Option<Crossing> {
        let p = t.map(|i| self.mesh.vertices[i]);
        let side = |k: usize| {
            let (i, j) = (t[k], t[(k + 1) % 3]);
            if i < j {
                perturbed_side(p[k], p[(k + 1) % 3], y, z)
            } else {
                -perturbed_side(p[(k + 1) % 3], p[k], y, z)
            }
        };
        let s = side(0);
        if s == 0 || side(1) != s || side(2) != s {
            return None;
        }
        let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
        if n[0] == 0.0 {
            return None;
        }
        Some((p[0][0] - (n[1] * (y - p[0][1]) + n[2] * (z - p[0][2])) / n[0], s))
    }

    /// Winding number of `p` from its own ray.
    #[cfg(test)]
    pub(super) fn winding(&self, p: V3) -> i32 {
        winding_beyond(&self.crossings(p[1], p[2]), p[0])
    }
}

/// Sum of the signs of the crossings beyond `x` on a sorted crossing list.
pub(super) fn winding_beyond(crossings: &[Crossing], x: f64) -> i32 {
    let first = crossings.partition_point(|c| c.0 <= x);
    crossings[first..].iter().map(|c| c.1).sum()
}

/// Side (+1 left, −1 right) of the point `(y, z) + (ε, ε²)` relative to the
/// directed (y, z) projection of `a → b`; 0 only for a zero-length edge.
fn perturbed_side(a: V3, b: V3, y: f64, z: f64) -> i32 {
    let (du, dv) = (b[1] - a[1], b[2] - a[2]);
    let det = du * (z - a[2]) - dv * (y - a[1]);
    // det(ε) = det − dv ε + du ε².
    let decisive = if det != 0.0 {
        det
    } else if dv != 0.0 {
        -dv
    } else {
        du
    };
    if decisive > 0.0 {
        1
    } else if decisive < 0.0 {
        -1
    } else {
        0
    }
}

/// Closest points on a triangle surface, triangles binned on a uniform 3-D
/// grid searched in growing shells round the query.
pub(super) struct SurfaceGrid<'a> {
    mesh: &'a TriMesh,
    lo: V3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<'a> SurfaceGrid<'a> {
    pub(super) fn new(mesh: &'a TriMesh) -> Self {
        let (lo, hi) =
            bounding_box(mesh.triangles.iter().flatten().map(|&v| mesh.vertices[v])).unwrap_or(([0.0; 3], [0.0; 3]));
        let extent = sub(hi, lo);
        let longest = extent.iter().copied().fold(f64::MIN_POSITIVE, f64::max);
        // About two triangles per occupied cell for a surface: cells of the
        // mean triangle size, never more than 256 per side.
        let area: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                norm(cross(
                    sub(mesh.vertices[t[1]], mesh.vertices[t[0]]),
                    sub(mesh.vertices[t[2]], mesh.vertices[t[0]]),
                ))
            })
            .sum::<f64>()
            / 2.0;
        let cell = (2.0 * area / mesh.triangles.len().max(1) as f64).sqrt().max(longest / 256.0);
        let dims = extent.map(|e| ((e / cell).floor() as usize + 1).min(257));
        let mut grid = SurfaceGrid { mesh, lo, cell, dims, start: Vec::new(), items: Vec::new() };
        let ranges: Vec<[[usize; 2]; 3]> = mesh
            .triangles
            .iter()
            .map(|t| {
                let (tlo, thi) = bounding_box(t.map(|i| mesh.vertices[i])).unwrap_or((lo, lo));
                std::array::from_fn(|a| [grid.clamped(a, tlo[a]), grid.clamped(a, thi[a])])
            })
            .collect();
        let n_cells = dims[0] * dims[1] * dims[2];
        let mut count = vec![0usize; n_cells + 1];
        let each_cell = |r: &[[usize; 2]; 3], f: &mut dyn FnMut(usize)| {
            for i in r[0][0]..=r[0][1] {
                for j in r[1][0]..=r[1][1] {
                    for k in r[2][0]..=r[2][1] {
                        f((i * dims[1] + j) * dims[2] + k);
                    }
                }
            }
        };
        for r in &ranges {
            each_cell(r, &mut |c| count[c + 1] += 1);
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0; count[n_cells]];
        for (t, r) in ranges.iter().enumerate() {
            each_cell(r, &mut |c| {
                items[fill[c]] = t;
                fill[c] += 1;
            });
        }
        grid.start = count;
        grid.items = items;
        grid
    }

    /// Cell index along `axis` without clamping (may lie outside the grid).
    fn raw(&self, axis: usize, v: f64) -> i64 {
        let k = ((v - self.lo[axis]) / self.cell).floor();
        if k.is_nan() {
            0
        } else {
            k.clamp(-1e9, 1e9) as i64
        }
    }

    fn clamped(&self, axis: usize, v: f64) -> usize {
        self.raw(axis, v).clamp(0, self.dims[axis] as i64 - 1) as usize
    }

    /// The closest surface point to `p` and its distance.
    pub(super) fn closest(&self, p: V3) -> (V3, f64) {
        let home: [i64; 3] = std::array::from_fn(|a| self.raw(a, p[a]));
        let dims = self.dims.map(|d| d as i64);
        // Rings beyond this contain no grid cell.
        let last_ring = (0..3).map(|a| home[a].abs().max((dims[a] - 1 - home[a]).abs())).max().unwrap_or(0);
        let mut best = (p, f64::INFINITY);
        for r in 0..=last_ring {
            for i in (home[0] - r).max(0)..=(home[0] + r).min(dims[0] - 1) {
                for j in (home[1] - r).max(0)..=(home[1] + r).min(dims[1] - 1) {
                    let on_shell_ij = (i - home[0]).abs() == r || (j - home[1]).abs() == r;
                    for k in (home[2] - r).max(0)..=(home[2] + r).min(dims[2] - 1) {
                        if !on_shell_ij && (k - home[2]).abs() != r {
                            continue;
                        }
                        let c = ((i * dims[1] + j) * dims[2] + k) as usize;
                        for &t in &self.items[self.start[c]..self.start[c + 1]] {
                            let tri = self.mesh.triangles[t].map(|v| self.mesh.vertices[v]);
                            let q = closest_on_triangle(p, tri);
                            let d = norm(sub(p, q));
                            if d < best.1 {
                                best = (q, d);
                            }
                        }
                    }
                }
            }
            // Every cell of a later ring is at least r cells away.
            if best.1 <= r as f64 * self.cell {
                break;
            }
        }
        best
    }
}

/// Closest point to `p` on triangle `[a, b, c]` (Ericson, Real-Time
/// Collision Detection, §5.1.5: Voronoi regions of vertices, edges, face).
pub(super) fn closest_on_triangle(p: V3, [a, b, c]: [V3; 3]) -> V3 {
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = sub(p, b);
    let (d3, d4) = (dot(ab, bp), dot(ac, bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return lerp(a, b, d1 / (d1 - d3));
    }
    let cp = sub(p, c);
    let (d5, d6) = (dot(ab, cp), dot(ac, cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return lerp(a, c, d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        return lerp(b, c, (d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = va + vb + vc;
    if denom.is_nan() || denom <= 0.0 {
        return a;
    }
    add(a, add(scale(ab, vb / denom), scale(ac, vc / denom)))
}
