//! Checking and measuring a surface: closed, manifold, consistently and
//! outwardly wound, non-degenerate; its volume, area, box and genus; and
//! normalisation to a chosen size.

use crate::engine::mesh::TriMesh;
use crate::math::{add, cross, dot, norm, scale, sub, V3};

use super::OrganError;

/// What [`check_surface`] measured on an accepted surface (units of the mesh;
/// millimetres for the project's meshes).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceReport {
    /// Vertices used by at least one triangle.
    pub vertices: usize,
    pub triangles: usize,
    pub edges: usize,
    /// Connected pieces (an organ is one).
    pub components: usize,
    pub volume_mm3: f64,
    pub area_mm2: f64,
    pub bbox_min: [f64; 3],
    pub bbox_max: [f64; 3],
    /// Total genus (number of handles) from the Euler characteristic
    /// `V − E + F = 2 (components − genus)`; 0 for a sphere-like organ.
    pub genus: i64,
}

/// Most triangles [`check_surface`] accepts: an organ surface finer than
/// this is decimated first (the capsule is meshed at about a thousand
/// nodes whatever the input; the check and the lattice's surface queries
/// scale with the input).
pub const MAX_SURFACE_TRIANGLES: usize = 2_000_000;

/// Checks that `mesh` bounds a solid and measures it. The checks, in the
/// order they are reported: not empty; indices in range; finite positions;
/// no degenerate triangle (repeated vertex, or area below 1e-12 of its
/// longest edge squared); every edge shared by at most two triangles
/// (manifold) and by at least two (closed); each edge traversed once in
/// each direction (consistent winding); the triangles round every vertex
/// forming a single fan (vertex-manifold, so the Euler characteristic gives
/// the genus); positive signed volume (outward winding); no two triangles
/// crossing (`intersect::self_intersections`: coplanar overlaps and folds
/// at a shared vertex are not detected); at most [`MAX_SURFACE_TRIANGLES`].
/// Unreferenced vertices are allowed and ignored.
pub fn check_surface(mesh: &TriMesh) -> Result<SurfaceReport, OrganError> {
    let report = check_topology(mesh)?;
    const SHOWN: usize = 1000;
    let crossing = super::intersect::self_intersections(mesh, SHOWN);
    if let Some(&example) = crossing.first() {
        return Err(OrganError::SelfIntersecting {
            pairs: crossing.len(),
            more: if crossing.len() >= SHOWN { " (or more)" } else { "" },
            example,
            example_nodes: example.map(|t| mesh.triangles[t]),
        });
    }
    Ok(report)
}

/// Every check of [`check_surface`] but the crossing triangles: closed,
/// manifold, consistently and outward wound, finite, not degenerate, not
/// too large (for a mesher's own output, whose crossings are counted
/// apart).
pub(crate) fn check_topology(mesh: &TriMesh) -> Result<SurfaceReport, OrganError> {
    if mesh.vertices.is_empty() || mesh.triangles.is_empty() {
        return Err(OrganError::Empty { vertices: mesh.vertices.len(), triangles: mesh.triangles.len() });
    }
    if mesh.triangles.len() > MAX_SURFACE_TRIANGLES {
        return Err(OrganError::TooLarge {
            triangles: mesh.triangles.len(),
            vertices: mesh.vertices.len(),
            limit: MAX_SURFACE_TRIANGLES,
        });
    }
    check_indices(mesh)?;
    let used = referenced_vertices(mesh);
    check_finite(mesh, &used)?;
    check_degenerate(mesh)?;
    let edges = edge_uses(&mesh.triangles);
    check_edges(&edges)?;
    check_vertex_fans(&mesh.triangles)?;

    let (bbox_min, bbox_max) = bounding_box(used.iter().map(|&v| mesh.vertices[v])).unwrap_or(([0.0; 3], [0.0; 3]));
    let centre = scale(add(bbox_min, bbox_max), 0.5);
    let (volume, area) = volume_and_area(mesh, centre);
    if volume.is_nan() || volume <= 0.0 {
        return Err(OrganError::InsideOut { volume });
    }
    let components = count_components(mesh, &used);
    let euler = used.len() as i64 - edges.len() as i64 + mesh.triangles.len() as i64;
    Ok(SurfaceReport {
        vertices: used.len(),
        triangles: mesh.triangles.len(),
        edges: edges.len(),
        components,
        volume_mm3: volume,
        area_mm2: area,
        bbox_min,
        bbox_max,
        genus: (2 * components as i64 - euler) / 2,
    })
}

fn check_indices(mesh: &TriMesh) -> Result<(), OrganError> {
    let n = mesh.vertices.len();
    for (triangle, t) in mesh.triangles.iter().enumerate() {
        if let Some(&index) = t.iter().find(|&&i| i >= n) {
            return Err(OrganError::IndexOutOfRange { triangle, index, vertices: n });
        }
    }
    Ok(())
}

/// Sorted indices of the vertices that some triangle uses.
fn referenced_vertices(mesh: &TriMesh) -> Vec<usize> {
    let mut used = vec![false; mesh.vertices.len()];
    mesh.triangles.iter().flatten().for_each(|&v| used[v] = true);
    (0..used.len()).filter(|&v| used[v]).collect()
}

fn check_finite(mesh: &TriMesh, used: &[usize]) -> Result<(), OrganError> {
    match used.iter().find(|&&v| !mesh.vertices[v].iter().all(|c| c.is_finite())) {
        Some(&vertex) => Err(OrganError::NonFinite { vertex, position: mesh.vertices[vertex] }),
        None => Ok(()),
    }
}

/// Zero area relative to the triangle's own size, so that the test means the
/// same in metres and in millimetres.
fn is_degenerate(mesh: &TriMesh, t: [usize; 3]) -> bool {
    if t[0] == t[1] || t[1] == t[2] || t[2] == t[0] {
        return true;
    }
    let p = t.map(|i| mesh.vertices[i]);
    let e = [sub(p[1], p[0]), sub(p[2], p[1]), sub(p[0], p[2])];
    let longest2 = e.iter().map(|&v| dot(v, v)).fold(0.0, f64::max);
    let twice_area = norm(cross(e[0], e[1]));
    twice_area.is_nan() || twice_area <= 1e-12 * longest2
}

fn check_degenerate(mesh: &TriMesh) -> Result<(), OrganError> {
    let mut bad = mesh.triangles.iter().enumerate().filter(|&(_, &t)| is_degenerate(mesh, t));
    if let Some((example_triangle, &nodes)) = bad.next() {
        return Err(OrganError::Degenerate { count: 1 + bad.count(), example_triangle, nodes });
    }
    Ok(())
}

/// One undirected edge: how many triangles use it and how many of those
/// traverse it from its lower to its higher vertex index.
#[derive(Debug, Clone, Copy)]
struct EdgeUse {
    edge: [usize; 2],
    faces: usize,
    forward: usize,
}

fn edge_uses(triangles: &[[usize; 3]]) -> Vec<EdgeUse> {
    let mut half: Vec<(usize, usize, bool)> = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            half.push((a.min(b), a.max(b), a < b));
        }
    }
    half.sort_unstable();
    half.chunk_by(|x, y| (x.0, x.1) == (y.0, y.1))
        .map(|g| EdgeUse { edge: [g[0].0, g[0].1], faces: g.len(), forward: g.iter().filter(|h| h.2).count() })
        .collect()
}

fn check_edges(edges: &[EdgeUse]) -> Result<(), OrganError> {
    if let Some(e) = edges.iter().find(|e| e.faces > 2) {
        return Err(OrganError::NonManifold { edge: e.edge, faces: e.faces });
    }
    let mut open = edges.iter().filter(|e| e.faces == 1);
    if let Some(e) = open.next() {
        return Err(OrganError::NotClosed { boundary_edges: 1 + open.count(), example_edge: e.edge });
    }
    let mut flipped = edges.iter().filter(|e| e.forward != 1);
    if let Some(e) = flipped.next() {
        return Err(OrganError::InconsistentOrientation { edges: 1 + flipped.count(), example_edge: e.edge });
    }
    Ok(())
}

/// Around each vertex, every triangle `(v, a, b)` links `a → b`; on a closed,
/// consistently wound surface these links form cycles, and the vertex is
/// manifold exactly when there is one cycle (two cones touching at a tip
/// give two).
fn check_vertex_fans(triangles: &[[usize; 3]]) -> Result<(), OrganError> {
    match vertex_fans(triangles).into_iter().find(|&(_, fans)| fans > 1) {
        Some((vertex, fans)) => Err(OrganError::NonManifoldVertex { vertex, fans }),
        None => Ok(()),
    }
}

/// Each used vertex with the number of fans its triangles form (see
/// [`check_vertex_fans`]; meaningful once the edges are manifold and
/// consistently wound).
fn vertex_fans(triangles: &[[usize; 3]]) -> Vec<(usize, usize)> {
    let mut corners: Vec<[usize; 3]> = Vec::with_capacity(3 * triangles.len());
    for t in triangles {
        corners.extend([[t[0], t[1], t[2]], [t[1], t[2], t[0]], [t[2], t[0], t[1]]]);
    }
    corners.sort_unstable();
    corners.chunk_by(|a, b| a[0] == b[0]).map(|fan| (fan[0][0], count_link_cycles(fan))).collect()
}

/// Where the boundary of a set of tetrahedra fails to be a manifold surface:
/// edges shared by more than two boundary faces and, only when there are
/// none, vertices whose boundary faces form more than one fan.
pub(super) fn boundary_defects(boundary: &[[usize; 3]]) -> (Vec<[usize; 2]>, Vec<usize>) {
    let edges: Vec<[usize; 2]> = edge_uses(boundary).into_iter().filter(|e| e.faces > 2).map(|e| e.edge).collect();
    if !edges.is_empty() {
        return (edges, Vec::new());
    }
    let vertices = vertex_fans(boundary).into_iter().filter(|&(_, fans)| fans > 1).map(|(v, _)| v).collect();
    (edges, vertices)
}

/// Cycles of the `from → to` links of one vertex's corners (sorted by `from`).
pub(super) fn count_link_cycles(corners: &[[usize; 3]]) -> usize {
    let mut seen = vec![false; corners.len()];
    let mut cycles = 0;
    for start in 0..corners.len() {
        if seen[start] {
            continue;
        }
        cycles += 1;
        let mut i = start;
        while !seen[i] {
            seen[i] = true;
            match corners.binary_search_by_key(&corners[i][2], |c| c[1]) {
                Ok(j) => i = j,
                Err(_) => break,
            }
        }
    }
    cycles
}

pub(super) fn bounding_box(points: impl IntoIterator<Item = V3>) -> Option<(V3, V3)> {
    let mut points = points.into_iter();
    let first = points.next()?;
    Some(points.fold((first, first), |(lo, hi), p| {
        (std::array::from_fn(|i| lo[i].min(p[i])), std::array::from_fn(|i| hi[i].max(p[i])))
    }))
}

/// Signed volume (divergence theorem, relative to `centre` to keep the sum
/// well conditioned far from the origin) and area.
pub(super) fn volume_and_area(mesh: &TriMesh, centre: V3) -> (f64, f64) {
    let mut volume = 0.0;
    let mut area = 0.0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| sub(mesh.vertices[i], centre));
        volume += dot(a, cross(b, c)) / 6.0;
        area += 0.5 * norm(cross(sub(b, a), sub(c, a)));
    }
    (volume, area)
}

fn count_components(mesh: &TriMesh, used: &[usize]) -> usize {
    let mut parent: Vec<usize> = (0..mesh.vertices.len()).collect();
    fn root(parent: &mut [usize], mut v: usize) -> usize {
        while parent[v] != v {
            parent[v] = parent[parent[v]];
            v = parent[v];
        }
        v
    }
    for t in &mesh.triangles {
        for k in 1..3 {
            let (a, b) = (root(&mut parent, t[0]), root(&mut parent, t[k]));
            parent[a] = b;
        }
    }
    used.iter().filter(|&&v| root(&mut parent, v) == v).count()
}

/// Moves the centre of the mesh's bounding box to the origin and, if
/// `longest_extent_mm` is a positive finite length, scales uniformly so the
/// longest box side equals it (for a file in metres, `Some(110.0)` gives an
/// organ 110 mm long). The box, not the volume centroid, is centred because
/// it is defined for any mesh, even an open or inside-out one.
pub fn normalise(mesh: &mut TriMesh, longest_extent_mm: Option<f64>) {
    let Some((lo, hi)) = bounding_box(mesh.vertices.iter().copied()) else { return };
    let centre = scale(add(lo, hi), 0.5);
    let extent = (0..3).map(|i| hi[i] - lo[i]).fold(0.0, f64::max);
    let factor = match longest_extent_mm {
        Some(l) if l.is_finite() && l > 0.0 && extent > 0.0 => l / extent,
        _ => 1.0,
    };
    for v in &mut mesh.vertices {
        *v = scale(sub(*v, centre), factor);
    }
}
