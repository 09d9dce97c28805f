//! Generated surface meshes: the graded annulus and disc of the membrane
//! patches, the icosphere of the capsules, and an axis-aligned box (the
//! simplest closed surface the organ loader accepts).

use std::collections::HashMap;

use super::TriMesh;
use crate::math::{add, norm, scale, V3};

/// A flat annulus `a ≤ R ≤ A` in the plane `z = 0`, meshed on rings equally
/// spaced in `ln R` with `n_theta` nodes each, so that every triangle is close
/// to right-isosceles at every radius (the indentation solution varies like
/// `ln R` near the probe, so this grading puts the nodes where the strain is).
/// Diagonals alternate so the mesh has no preferred twist. Returns the mesh
/// and each vertex's ring index (0 at the probe edge, last at the clamp).
pub fn annulus(inner: f64, outer: f64, n_theta: usize) -> (TriMesh, Vec<usize>) {
    let n_theta = n_theta.max(6);
    let dtheta = 2.0 * std::f64::consts::PI / n_theta as f64;
    let log_span = (outer / inner).ln();
    let n_rings = ((log_span / dtheta).ceil() as usize).max(1);
    let mut vertices = Vec::with_capacity((n_rings + 1) * n_theta);
    let mut ring = Vec::with_capacity(vertices.capacity());
    for i in 0..=n_rings {
        let r = if i == n_rings { outer } else { inner * (log_span * i as f64 / n_rings as f64).exp() };
        for j in 0..n_theta {
            let t = dtheta * j as f64;
            vertices.push([r * t.cos(), r * t.sin(), 0.0]);
            ring.push(i);
        }
    }
    let id = |i: usize, j: usize| i * n_theta + j % n_theta;
    let mut triangles = Vec::with_capacity(2 * n_rings * n_theta);
    for i in 0..n_rings {
        for j in 0..n_theta {
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j), id(i + 1, j + 1));
            if (i + j) % 2 == 0 {
                triangles.push([a, c, d]);
                triangles.push([a, d, b]);
            } else {
                triangles.push([a, c, b]);
                triangles.push([b, c, d]);
            }
        }
    }
    (TriMesh { vertices, triangles }, ring)
}

/// A flat disc of radius `outer` whose rings are equally spaced in `ln R`
/// outward from `probe_radius` (as [`annulus`]) and continue inward at the
/// same log spacing down to `probe_radius / 8`, closed by a fan around a
/// centre node. For contact problems where the membrane under the probe
/// matters. Returns the mesh and each vertex's ring index counted from the
/// centre (0 = centre node); `probe_ring` is the ring at `probe_radius`.
pub fn disc(probe_radius: f64, outer: f64, n_theta: usize) -> (TriMesh, Vec<usize>, usize) {
    let (ann, ann_ring) = annulus(probe_radius, outer, n_theta);
    let n_theta = ann.vertices.len() / (ann_ring.iter().max().unwrap() + 1);
    let n_outer = *ann_ring.iter().max().unwrap();
    let step = (outer / probe_radius).ln() / n_outer as f64;
    let n_inner = ((8.0f64).ln() / step).ceil() as usize;
    let mut vertices = vec![[0.0, 0.0, 0.0]];
    let mut ring = vec![0];
    let dtheta = 2.0 * std::f64::consts::PI / n_theta as f64;
    for k in (1..=n_inner).rev() {
        let r = probe_radius * (-(k as f64) * step).exp();
        for j in 0..n_theta {
            let t = dtheta * j as f64;
            vertices.push([r * t.cos(), r * t.sin(), 0.0]);
            ring.push(n_inner + 1 - k);
        }
    }
    let offset = vertices.len();
    vertices.extend(ann.vertices.iter().copied());
    ring.extend(ann_ring.iter().map(|r| r + n_inner + 1));
    let id = |i: usize, j: usize| 1 + (i - 1) * n_theta + j % n_theta;
    let mut triangles = vec![];
    for j in 0..n_theta {
        triangles.push([0, id(1, j), id(1, j + 1)]);
    }
    for i in 1..=n_inner {
        for j in 0..n_theta {
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j), id(i + 1, j + 1));
            if (i + j) % 2 == 0 {
                triangles.extend([[a, c, d], [a, d, b]]);
            } else {
                triangles.extend([[a, c, b], [b, c, d]]);
            }
        }
    }
    debug_assert_eq!(id(n_inner + 1, 0), offset);
    triangles.extend(ann.triangles.iter().map(|t| [t[0] + offset, t[1] + offset, t[2] + offset]));
    (TriMesh { vertices, triangles }, ring, n_inner + 1)
}

/// A sphere of radius `radius` centred at the origin, by `subdivisions`
/// midpoint refinements of the icosahedron projected onto the sphere;
/// outward-oriented triangles. The icosahedron stands on a vertex, so there
/// are nodes at both poles `(0, 0, ±r)` and, from one refinement on, on the
/// equator `z = 0`. Level `n` has `10·4ⁿ + 2` nodes.
pub fn icosphere(radius: f64, subdivisions: usize) -> TriMesh {
    let z = 1.0 / 5f64.sqrt();
    let rr = 2.0 * z;
    let mut vertices: Vec<V3> = vec![[0.0, 0.0, 1.0]];
    for k in 0..5 {
        let t = 2.0 * std::f64::consts::PI * k as f64 / 5.0;
        vertices.push([rr * t.cos(), rr * t.sin(), z]);
    }
    for k in 0..5 {
        let t = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / 5.0;
        vertices.push([rr * t.cos(), rr * t.sin(), -z]);
    }
    vertices.push([0.0, 0.0, -1.0]);
    let mut triangles = vec![];
    for k in 0..5 {
        let (u0, u1) = (1 + k, 1 + (k + 1) % 5);
        let (l0, l1) = (6 + k, 6 + (k + 1) % 5);
        triangles.push([0, u0, u1]);
        triangles.push([u0, l0, u1]);
        triangles.push([u1, l0, l1]);
        triangles.push([11, l1, l0]);
    }
    refine_on_unit_sphere(&mut vertices, &mut triangles, subdivisions);
    for v in &mut vertices {
        v.iter_mut().for_each(|c| *c *= radius);
    }
    TriMesh { vertices, triangles }
}

/// Refines a triangulation of the unit sphere `levels` times: each triangle
/// splits into four at its edge midpoints, each new vertex pushed out onto
/// the sphere. Vertex order is deterministic (the midpoints of a triangle's
/// edges `ab`, `bc`, `ca` in triangle order) and winding is kept, so meshes
/// built on it (the capsules' [`icosphere`] and the bundled spleen) are
/// reproducible node for node.
pub(crate) fn refine_on_unit_sphere(vertices: &mut Vec<V3>, triangles: &mut Vec<[usize; 3]>, levels: usize) {
    for _ in 0..levels {
        let mut midpoints: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, vertices: &mut Vec<V3>| -> usize {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let m = add(vertices[a], vertices[b]);
                vertices.push(scale(m, 1.0 / norm(m)));
                vertices.len() - 1
            })
        };
        let mut next = Vec::with_capacity(4 * triangles.len());
        for &[a, b, c] in triangles.iter() {
            let (ab, bc, ca) = (mid(a, b, vertices), mid(b, c, vertices), mid(c, a, vertices));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        *triangles = next;
    }
}

/// The axis-aligned box from `origin` to `origin + size`, outward wound:
/// corner `i` is at `origin + size × (i & 1, (i >> 1) & 1, i >> 2)`, two
/// triangles a face (12 in all).
pub fn cuboid(origin: V3, size: V3) -> TriMesh {
    let vertices = (0..8)
        .map(|i: usize| {
            let c = [(i & 1) as f64, ((i >> 1) & 1) as f64, (i >> 2) as f64];
            std::array::from_fn(|a| origin[a] + size[a] * c[a])
        })
        .collect();
    let triangles = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriMesh { vertices, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::volume::EnclosedVolume;

    #[test]
    fn annulus_covers_the_ring_area_with_ccw_triangles() {
        let (m, ring) = annulus(2.25, 22.35, 64);
        let n_rings = *ring.iter().max().unwrap();
        assert_eq!(m.vertices.len(), (n_rings + 1) * 64);
        let mut area = 0.0;
        for t in &m.triangles {
            let (p, q, r) = (m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
            let z = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
            assert!(z > 0.0, "clockwise triangle {t:?}");
            area += 0.5 * z;
        }
        // Polygon rings: area of the annulus of inscribed 64-gons.
        let poly = |r: f64| 0.5 * 64.0 * r * r * (2.0 * std::f64::consts::PI / 64.0).sin();
        assert!((area - (poly(22.35) - poly(2.25))).abs() < 1e-9 * area);
    }

    #[test]
    fn disc_is_a_conforming_ccw_mesh_of_the_whole_polygon() {
        let (m, ring, probe) = disc(2.25, 22.35, 32);
        let mut area = 0.0;
        for t in &m.triangles {
            let (p, q, r) = (m.vertices[t[0]], m.vertices[t[1]], m.vertices[t[2]]);
            let z = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
            assert!(z > 0.0);
            area += 0.5 * z;
        }
        let poly = |r: f64| 0.5 * 32.0 * r * r * (2.0 * std::f64::consts::PI / 32.0).sin();
        assert!((area - poly(22.35)).abs() < 1e-9 * area);
        let r_probe = m.vertices[ring.iter().position(|&r| r == probe).unwrap()][0];
        assert!((r_probe - 2.25).abs() < 1e-12);
        // Every edge is shared by two triangles except on the outer rim.
        let mut edges = std::collections::HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                let (a, b) = (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]));
                *edges.entry((a, b)).or_insert(0) += 1;
            }
        }
        let rim = *ring.iter().max().unwrap();
        for ((a, b), n) in edges {
            let on_rim = ring[a] == rim && ring[b] == rim;
            assert_eq!(n, if on_rim { 1 } else { 2 }, "edge {a}-{b}");
        }
    }

    #[test]
    fn a_cuboid_is_closed_outward_with_its_volume() {
        let m = cuboid([1.0, -2.0, 3.0], [60.0, 45.0, 30.0]);
        let volume: f64 = m
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| m.vertices[k]);
                (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                    + a[2] * (b[0] * c[1] - b[1] * c[0]))
                    / 6.0
            })
            .sum();
        assert!((volume - 60.0 * 45.0 * 30.0).abs() < 1e-6, "{volume}");
        assert!(crate::engine::organ::check_surface(&m).is_ok());
        let obj = m.to_obj();
        assert_eq!(obj.lines().count(), 20);
        assert!(obj.starts_with("v 1 -2 3\n") && obj.ends_with("f 4 8 6\n"), "{obj}");
    }

    #[test]
    fn icosphere_is_closed_outward_and_converges_to_the_sphere() {
        let mut prev = f64::INFINITY;
        for level in 0..4 {
            let m = icosphere(2.0, level);
            assert_eq!(m.vertices.len(), 10 * 4usize.pow(level as u32) + 2);
            assert_eq!(m.triangles.len(), 20 * 4usize.pow(level as u32));
            let v = EnclosedVolume::new(&m).unwrap().target();
            let exact = 4.0 / 3.0 * std::f64::consts::PI * 8.0;
            let err = 1.0 - v / exact;
            // Inscribed polyhedron: below the sphere, error falling ~4× per level.
            assert!(err > 0.0 && err < prev / 3.0, "level {level}: {err}");
            prev = err;
            assert!(m.vertices.iter().all(|p| ((p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() - 2.0).abs() < 1e-12));
        }
        let m = icosphere(1.0, 1);
        assert!(m.vertices.iter().any(|p| p[2].abs() < 1e-15));
        assert_eq!(m.vertices[0], [0.0, 0.0, 1.0]);
        assert_eq!(m.vertices[11], [0.0, 0.0, -1.0]);
    }
}
