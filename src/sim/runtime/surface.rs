//! The capsule as the front end draws it: its render mesh and the
//! principal tensions of its triangles.

use crate::engine::solver::V3;
use crate::math::{dot, sub};
use crate::mechanics::material::MembraneLaw;
use crate::sim::spleen::OrganBody;

/// The capsule as the renderer sees it: its vertices (a subset of the
/// organ's nodes, in render order) and triangles indexing them.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceMesh {
    /// Organ node of each render vertex.
    pub nodes: Vec<usize>,
    /// Triangles into the render vertices, wound counter-clockwise seen
    /// from outside.
    pub triangles: Vec<[u32; 3]>,
    /// Rest positions of the render vertices (mm).
    pub rest: Vec<[f32; 3]>,
}

impl SurfaceMesh {
    pub(super) fn new(organ: &OrganBody) -> Self {
        let mut nodes: Vec<usize> = organ.tets.boundary.iter().flatten().copied().collect();
        nodes.sort_unstable();
        nodes.dedup();
        let mut index = vec![u32::MAX; organ.tets.vertices.len()];
        for (i, &n) in nodes.iter().enumerate() {
            index[n] = i as u32;
        }
        let triangles = organ.tets.boundary.iter().map(|t| t.map(|n| index[n])).collect();
        let rest = nodes.iter().map(|&n| organ.tets.vertices[n].map(|v| v as f32)).collect();
        Self { nodes, triangles, rest }
    }

    /// Render-order positions of the nodes `x`.
    pub fn positions(&self, x: &[V3]) -> Vec<[f32; 3]> {
        self.nodes.iter().map(|&n| x[n].map(|v| v as f32)).collect()
    }
}

/// Principal stretches and tensions of the capsule triangles.
#[derive(Debug, Clone)]
pub struct TensionField {
    triangles: Vec<[usize; 3]>,
    /// `G₀⁻¹` of each triangle (symmetric: `[a, b, c]` = `[[a, b], [b, c]]`).
    inverse_metric: Vec<[f64; 3]>,
}

fn gram(x: &[V3], t: &[usize; 3]) -> [f64; 3] {
    let (e1, e2) = (sub(x[t[1]], x[t[0]]), sub(x[t[2]], x[t[0]]));
    [dot(e1, e1), dot(e1, e2), dot(e2, e2)]
}

impl TensionField {
    /// Triangles `triangles` on the stress-free positions `rest`. Degenerate
    /// triangles (the capsule elements reject them too) get no tension.
    pub fn new(rest: &[V3], triangles: &[[usize; 3]]) -> Self {
        let inverse_metric = triangles
            .iter()
            .map(|t| {
                let [a, b, c] = gram(rest, t);
                let det = a * c - b * b;
                if det > 0.0 {
                    [c / det, -b / det, a / det]
                } else {
                    [0.0; 3]
                }
            })
            .collect();
        Self { triangles: triangles.to_vec(), inverse_metric }
    }

    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// Principal stretches `(λ1 ≥ λ2)` of triangle `k` at positions `x`.
    pub fn stretches(&self, x: &[V3], k: usize) -> (f64, f64) {
        let [ia, ib, ic] = self.inverse_metric[k];
        let [a, b, c] = gram(x, &self.triangles[k]);
        // M = G₀⁻¹ G; its trace and determinant are C's invariants.
        let m = [[ia * a + ib * b, ia * b + ib * c], [ib * a + ic * b, ib * b + ic * c]];
        let i1 = m[0][0] + m[1][1];
        let i2 = (m[0][0] * m[1][1] - m[0][1] * m[1][0]).max(0.0);
        let disc = (0.25 * i1 * i1 - i2).max(0.0).sqrt();
        let (big, small) = (0.5 * i1 + disc, (0.5 * i1 - disc).max(0.0));
        (big.sqrt(), small.sqrt())
    }

    /// Largest principal tension of each triangle (N/mm of reference
    /// length), 0 for compressed or degenerate triangles and where the law
    /// cannot be evaluated (a collapsed triangle is not a tension).
    pub fn tensions<L: MembraneLaw + ?Sized>(&self, law: &L, x: &[V3]) -> Vec<f64> {
        let mut out = vec![];
        self.tensions_into(law, x, &mut out);
        out
    }

    /// [`TensionField::tensions`] into `out`, reusing its storage.
    pub fn tensions_into<L: MembraneLaw + ?Sized>(&self, law: &L, x: &[V3], out: &mut Vec<f64>) {
        out.clear();
        out.extend((0..self.len()).map(|k| {
            let (l1, l2) = self.stretches(x, k);
            law.tensions(l1, l2).map(|t| t.t1.max(t.t2).max(0.0)).unwrap_or(0.0)
        }));
    }
}
