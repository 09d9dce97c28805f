//! Surface-graded tetrahedralisation of any closed surface: the body-fitted
//! lattice, with its boundary layer refined so that the capsule is the
//! lattice boundary divided 1-to-4 and projected onto the surface.

use std::collections::HashMap;

use crate::engine::mesh::TriMesh;
use crate::math::{add, scale, tet_volume_of, V3};

use super::check::volume_and_area;
use super::inside::SurfaceGrid;
use super::lattice::tetrahedralize;
use super::project::project_new_capsule_nodes;
use super::tet_mesh::{boundary_faces, TetMesh};
use super::OrganError;

/// Capsule nodes of the engine benchmark's default mesh
/// ([`super::spleen_tets`] at [`super::SPLEEN_CAPSULE_FREQUENCY`]): the
/// resolution [`graded_tets`] aims a loaded organ's capsule at.
pub const BENCHMARK_CAPSULE_NODES: usize = 1002;

/// A tetrahedral mesh of the closed surface `surface` (mm) graded towards
/// it, with about `capsule_nodes` nodes on the capsule.
///
/// Why this construction: the mechanics that need resolving finely — the
/// capsule membrane and instrument contact — live on the surface, and a
/// uniform lattice pays for capsule resolution with volume elements
/// cubically. The lattice ([`tetrahedralize`]) is robust on any closed
/// surface (it is tested on the reference spleens), so it gives the coarse
/// interior; its boundary layer is then refined by edge bisection:
/// 1. the lattice spacing is chosen so that its boundary has about
///    `(capsule_nodes + 6) / 4` vertices (one correction of a first guess
///    from the area; a closed triangulation with `V` vertices has `3V − 6`
///    edges, and the 1-to-4 division adds one node per edge);
/// 2. every edge of a boundary triangle gets its midpoint; each face of
///    every tetrahedron is divided by a rule that depends only on the face
///    (so the two tetrahedra sharing it agree): unchanged with no marked
///    edge, midpoint to the opposite corner with one, a corner triangle and
///    the quadrilateral's diagonal from the lower-numbered midpoint with
///    two, 1-to-4 with three;
/// 3. a tetrahedron with one marked edge is bisected (2 tetrahedra), one
///    whose marked edges are exactly one face's is that face's 1-to-4
///    division coned to the opposite corner (4), any other pattern is its
///    divided faces coned to its centroid (a new node): conforming, and
///    positive because a tetrahedron is convex and the division planar;
/// 4. the new capsule nodes are moved towards their closest surface point
///    (chord sag, mostly a fraction of a millimetre) as far as every
///    tetrahedron round them keeps a third of its volume and no capsule
///    triangle turns over or crosses another
///    (`project::project_new_capsule_nodes`: on a rim thinner than the spacing
///    the closest point lies sideways, and unguarded moves crossed 14
///    triangle pairs on the male HuBMAP spleen).
///
/// The capsule is the 1-to-4 division of the fitted lattice boundary, so
/// it is a closed manifold with every node on or near the surface, and
/// free of crossing triangles where that boundary is (measured on the
/// reference spleens; the projection creates none).
pub fn graded_tets(surface: &TriMesh, capsule_nodes: usize) -> Result<TetMesh, OrganError> {
    let (_, area) = volume_and_area(surface, [0.0; 3]);
    let target = ((capsule_nodes.max(50) + 6) / 4) as f64;
    // A closed lattice boundary of spacing s has roughly area / (0.6 s²) vertices.
    let mut spacing = (area / (0.6 * target)).sqrt();
    if !(spacing.is_finite() && spacing > 0.0) {
        return Err(OrganError::InvalidSpacing { spacing_mm: spacing });
    }
    let mut lattice = tetrahedralize(surface, spacing)?;
    let boundary_vertices = count_boundary_vertices(&lattice);
    let off = boundary_vertices as f64 / target;
    if !(0.85..=1.15).contains(&off) {
        spacing *= off.sqrt();
        lattice = tetrahedralize(surface, spacing)?;
    }
    let mut mesh = refine_boundary_layer(&lattice);
    project_new_capsule_nodes(&mut mesh, lattice.vertices.len(), &SurfaceGrid::new(surface));
    Ok(mesh)
}

fn count_boundary_vertices(mesh: &TetMesh) -> usize {
    let mut v: Vec<usize> = mesh.boundary.iter().flatten().copied().collect();
    v.sort_unstable();
    v.dedup();
    v.len()
}

fn edge_key(a: usize, b: usize) -> [usize; 2] {
    [a.min(b), a.max(b)]
}

/// The lattice with every boundary edge bisected (steps 2 and 3 of
/// [`graded_tets`]); new nodes are numbered after the lattice's.
fn refine_boundary_layer(lattice: &TetMesh) -> TetMesh {
    let mut x = lattice.vertices.clone();
    let mut midpoint: HashMap<[usize; 2], usize> = HashMap::new();
    for t in &lattice.boundary {
        for k in 0..3 {
            let e = edge_key(t[k], t[(k + 1) % 3]);
            midpoint.entry(e).or_insert_with(|| {
                x.push(scale(add(x[e[0]], x[e[1]]), 0.5));
                x.len() - 1
            });
        }
    }
    let mid = |a: usize, b: usize| midpoint.get(&edge_key(a, b)).copied();
    let mut tets = Vec::with_capacity(4 * lattice.tets.len());
    for &t in &lattice.tets {
        let pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
        let marked: Vec<(usize, usize)> = pairs.into_iter().filter(|&(i, j)| mid(t[i], t[j]).is_some()).collect();
        match marked.len() {
            0 => tets.push(t),
            1 => {
                let (i, j) = marked[0];
                let m = mid(t[i], t[j]).expect("marked");
                let (mut a, mut b) = (t, t);
                a[j] = m;
                b[i] = m;
                tets.extend([a, b]);
            }
            _ => {
                // One face fully marked and nothing else: cone its 1-to-4 to the apex.
                let face_of =
                    (0..4).find(|&apex| marked.len() == 3 && marked.iter().all(|&(i, j)| i != apex && j != apex));
                if let Some(apex) = face_of {
                    let [a, b, c] = face_corners(t, apex);
                    let (ab, bc, ca) =
                        (mid(a, b).expect("marked"), mid(b, c).expect("marked"), mid(c, a).expect("marked"));
                    let d = t[apex];
                    for f in [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]] {
                        tets.push(positive([f[0], f[1], f[2], d], &x));
                    }
                } else {
                    let centre = x.len();
                    x.push(scale(t.iter().fold([0.0; 3], |s, &n| add(s, x[n])), 0.25));
                    for apex in 0..4 {
                        for f in divided_face(face_corners(t, apex), &mid) {
                            tets.push(positive([f[0], f[1], f[2], centre], &x));
                        }
                    }
                }
            }
        }
    }
    let boundary = boundary_faces(&tets);
    TetMesh { vertices: x, tets, boundary }
}

/// The face of `t` opposite corner `apex`.
fn face_corners(t: [usize; 4], apex: usize) -> [usize; 3] {
    let mut f = [0; 3];
    let mut k = 0;
    for (i, &n) in t.iter().enumerate() {
        if i != apex {
            f[k] = n;
            k += 1;
        }
    }
    f
}

/// The triangles a face is divided into, by a rule that depends only on the
/// face's nodes and marked edges (step 2 of [`graded_tets`]).
fn divided_face(f: [usize; 3], mid: &impl Fn(usize, usize) -> Option<usize>) -> Vec<[usize; 3]> {
    // Rotate so that the marked edges come first: edge k is (f[k], f[k+1]).
    let marks = [mid(f[0], f[1]), mid(f[1], f[2]), mid(f[2], f[0])];
    match marks.iter().filter(|m| m.is_some()).count() {
        0 => vec![f],
        1 => {
            let k = (0..3).find(|&k| marks[k].is_some()).expect("one marked");
            let (a, b, c, m) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3], marks[k].expect("marked"));
            vec![[a, m, c], [m, b, c]]
        }
        2 => {
            // The unmarked edge is (b, c); the marked ones meet at a.
            let k = (0..3).find(|&k| marks[k].is_none()).expect("one unmarked");
            let (b, c, a) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
            let (mab, mca) = (mid(a, b).expect("marked"), mid(c, a).expect("marked"));
            let mut out = vec![[a, mab, mca]];
            // The quadrilateral mab b c mca, cut from the lower-numbered midpoint.
            if mab < mca {
                out.extend([[mab, b, c], [mab, c, mca]]);
            } else {
                out.extend([[mca, mab, b], [mca, b, c]]);
            }
            out
        }
        _ => {
            let [a, b, c] = f;
            let (ab, bc, ca) = (marks[0].expect("marked"), marks[1].expect("marked"), marks[2].expect("marked"));
            vec![[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
        }
    }
}

/// `t` with two nodes swapped if its volume is negative.
fn positive(t: [usize; 4], x: &[V3]) -> [usize; 4] {
    if tet_volume_of(x, t) < 0.0 {
        [t[0], t[2], t[1], t[3]]
    } else {
        t
    }
}
