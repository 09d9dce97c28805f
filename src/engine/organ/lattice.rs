//! Lattice tetrahedralisation of a loaded surface: Kuhn tetrahedra of a
//! cubic lattice kept by winding number, made manifold, fitted to the
//! surface and cleaned of blocking slivers.

use std::collections::{HashMap, HashSet};

use crate::engine::mesh::TriMesh;
use crate::math::{add, cross, dot, scale, tet_volume_of, V3};

use super::check::{boundary_defects, bounding_box, check_surface, count_link_cycles};
use super::fit::{fit_boundary, incident_tets, FIT_TOLERANCE, MIN_VOLUME_FRACTION};
use super::inside::{winding_beyond, Crossing, RayCaster, SurfaceGrid};
use super::tet_mesh::{boundary_faces, drop_unreferenced, outward_faces, sorted_faces, TetMesh};
use super::OrganError;

/// Largest lattice accepted (cells of the bounding box), so that a spacing
/// typed in the wrong unit fails fast instead of exhausting memory.
const MAX_LATTICE_CELLS: usize = 50_000_000;

/// Rounds of removing the flat tetrahedra that block fitting, each followed
/// by a new fit.
const SLIVER_ROUNDS: usize = 16;

/// Rounds of widening a removal that pinches the boundary.
const PINCH_EXTENSIONS: usize = 3;

/// Boundary-only tetrahedra up to this fraction of the lattice volume may be
/// removed to undo a pinch.
const EXTENSION_VOLUME_FRACTION: f64 = 0.5;

/// Largest star (in tetrahedra) of a stuck vertex that may be deleted whole.
const MAX_SPIKE_TETS: usize = 8;

/// Bound on the rounds of [`Lattice::make_manifold`].
const LATTICE_REPAIR_ROUNDS: usize = 32;

/// The six Kuhn (Freudenthal) tetrahedra of the unit cube as corner codes
/// (bit 0 = x, bit 1 = y, bit 2 = z): for each permutation of the axes, the
/// path from corner 0 to corner 7 stepping along one axis at a time, ordered
/// to have positive volume (checked by a test).
pub(super) const KUHN: [[usize; 4]; 6] =
    [[0, 1, 3, 7], [0, 1, 7, 5], [0, 2, 7, 3], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 7, 6]];

/// Fills the closed surface with tetrahedra of a regular lattice of cubes of
/// edge `spacing_mm` and fits the boundary to the surface.
///
/// 1. The surface must pass [`check_surface`] (its error is returned as is).
/// 2. The bounding box, padded by a cell, is covered with cubes, each split
///    into the six Kuhn (Freudenthal) tetrahedra round its main diagonal —
///    a split that is identical in every cube, so neighbouring cubes share
///    their face diagonals and the mesh is conforming without alternation.
/// 3. A tetrahedron is kept when its centroid has winding number > 0 with
///    respect to the surface (`RayCaster`: exact-tie-free ray crossing
///    along +x on a (y, z) triangle grid; the six centroid rows of each
///    lattice row share one ray each, so this is fast for any triangle
///    count).
/// 4. The kept set is made to have a manifold boundary: lattice tetrahedra
///    are added round edges and vertices where two sheets of the boundary
///    touch (`Lattice::make_manifold`), then enclosed voids are filled.
/// 5. The boundary is fitted (`fit_boundary`): each boundary vertex moves
///    towards its closest point on the surface (input triangles on a
///    uniform grid) by the largest of `FIT_STEPS` that leaves every
///    incident tetrahedron with at least `MIN_VOLUME_FRACTION` of its
///    lattice volume, sliding along the tetrahedra that stop it; interior
///    vertices relax to make room. Several sweeps.
/// 6. Flat boundary-only tetrahedra that still hold a vertex away from the
///    surface are removed where that keeps the boundary manifold
///    (`blocking_groups`, `remove_keeping_manifold`), and the fit is
///    repeated, up to `SLIVER_ROUNDS` times. Unreferenced vertices are
///    dropped and the boundary faces (used by one tetrahedron) returned,
///    wound outwards.
///
/// Every tetrahedron keeps at least 10 % of its lattice volume, so none is
/// inverted. On the bundled and the reference spleens the boundary is a
/// closed manifold genus-0 surface with every vertex within 0.45 spacings
/// of the input (mostly within 0.02); this is measured, not guaranteed:
/// parts of the organ thinner than a spacing may fit less closely. The
/// volume is slightly low (the boundary triangles are chords of a mostly
/// convex surface): about −4 % at 8 mm and −1.5 % at 5 mm for a 110 mm spleen.
pub fn tetrahedralize(surface: &TriMesh, spacing_mm: f64) -> Result<TetMesh, OrganError> {
    check_surface(surface)?;
    if !(spacing_mm.is_finite() && spacing_mm > 0.0) {
        return Err(OrganError::InvalidSpacing { spacing_mm });
    }
    let (lo, hi) =
        bounding_box(surface.triangles.iter().flatten().map(|&v| surface.vertices[v])).unwrap_or(([0.0; 3], [0.0; 3]));
    let lattice = Lattice::covering(lo, hi, spacing_mm)?;
    let mut keys = lattice.inside_tets(&RayCaster::new(surface));
    if keys.is_empty() {
        let extent_mm = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
        return Err(OrganError::NoTetsInside { spacing_mm, extent_mm });
    }
    lattice.make_manifold(&mut keys);
    lattice.fill_cavities(&mut keys);
    let (vertices, tets) = lattice.compact(&keys);
    let grid = SurfaceGrid::new(surface);
    let rest_volume = spacing_mm.powi(3) / 6.0;
    let mut mesh = TetMesh { vertices, boundary: boundary_faces(&tets), tets };
    let mut refused = Refused::default();
    for round in 0..=SLIVER_ROUNDS {
        fit_boundary(&mut mesh, &grid, rest_volume);
        if round == SLIVER_ROUNDS {
            break;
        }
        let groups = blocking_groups(&mesh, &grid, spacing_mm, rest_volume, &mut refused);
        if groups.is_empty() {
            break;
        }
        remove_keeping_manifold(&mut mesh, groups, &mut refused, rest_volume);
    }
    Ok(drop_unreferenced(mesh))
}

/// Removals already refused because they would have made the boundary
/// non-manifold, so that later rounds do not try them again.
#[derive(Debug, Default)]
struct Refused {
    /// Single flat tetrahedra.
    tets: HashSet<[usize; 4]>,
    /// Vertices whose blocking tetrahedra were tried all together.
    together: HashSet<usize>,
    /// Vertices whose whole star was tried.
    vertices: HashSet<usize>,
}

/// Tetrahedra to remove because they stop a boundary vertex from reaching
/// the surface, in groups removed together or not at all.
///
/// A vertex is stuck while it is farther than [`FIT_TOLERANCE`] spacings
/// from the surface; the tetrahedra stopping it are the flat ones (volume at
/// most twice the floor) round it. Only flat tetrahedra with all four
/// vertices and at least one face on the boundary are removed (one with all
/// faces shared would leave a cavity): they lie along the surface and must
/// become flat as their vertices reach it, and removing them exposes no
/// vertex that is not already being fitted (removing tetrahedra with an
/// interior vertex digs holes instead). Each such tetrahedron is a group of
/// its own; where all of them were refused, they are tried together, and
/// then, if the stuck vertex is a small spike of boundary-only tetrahedra,
/// its whole star, which deletes the vertex.
fn blocking_groups(
    mesh: &TetMesh,
    grid: &SurfaceGrid<'_>,
    spacing: f64,
    rest_volume: f64,
    refused: &mut Refused,
) -> Vec<Vec<[usize; 4]>> {
    let mut on_boundary = vec![false; mesh.vertices.len()];
    mesh.boundary.iter().flatten().for_each(|&v| on_boundary[v] = true);
    let incident = incident_tets(mesh.vertices.len(), &mesh.tets);
    let flat = 2.0 * MIN_VOLUME_FRACTION * rest_volume;
    let boundary_faces: HashSet<[usize; 3]> = mesh
        .boundary
        .iter()
        .map(|f| {
            let mut f = *f;
            f.sort_unstable();
            f
        })
        .collect();
    // All four vertices on the boundary and at least one face on it: a
    // tetrahedron whose faces are all shared would leave a cavity.
    let on_surface = |t: usize| {
        mesh.tets[t].iter().all(|&w| on_boundary[w])
            && sorted_faces(mesh.tets[t]).iter().any(|f| boundary_faces.contains(f))
    };
    let mut chosen: HashSet<usize> = HashSet::new();
    let mut groups = Vec::new();
    for v in (0..mesh.vertices.len()).filter(|&v| on_boundary[v]) {
        if grid.closest(mesh.vertices[v]).1 <= FIT_TOLERANCE * spacing {
            continue;
        }
        let blocking: Vec<usize> = incident[v]
            .iter()
            .copied()
            .filter(|&t| on_surface(t) && tet_volume_of(&mesh.vertices, mesh.tets[t]) <= flat)
            .collect();
        let free: Vec<usize> = blocking.iter().copied().filter(|&t| !refused.tets.contains(&mesh.tets[t])).collect();
        if !free.is_empty() {
            for t in free {
                if chosen.insert(t) {
                    groups.push(vec![mesh.tets[t]]);
                }
            }
        } else if blocking.len() > 1 && refused.together.insert(v) {
            if blocking.iter().all(|t| !chosen.contains(t)) {
                chosen.extend(blocking.iter().copied());
                groups.push(blocking.iter().map(|&t| mesh.tets[t]).collect());
            }
        } else if !blocking.is_empty()
            && incident[v].len() <= MAX_SPIKE_TETS
            && incident[v].iter().all(|&t| on_surface(t))
            && refused.vertices.insert(v)
            && incident[v].iter().all(|t| !chosen.contains(t))
        {
            chosen.extend(incident[v].iter().copied());
            groups.push(incident[v].iter().map(|&t| mesh.tets[t]).collect());
        }
    }
    groups
}

/// Removes the groups of tetrahedra `groups` from `mesh` one group at a
/// time, keeping the boundary a manifold surface. Removing tetrahedra only
/// changes the boundary at their own vertices, so only those are checked.
/// Where a removal pinches the boundary (an edge or vertex where two sheets
/// meet), the flat boundary-only tetrahedra round the pinch are removed as
/// well, up to [`PINCH_EXTENSIONS`] times; if the pinch persists, the group
/// is put back and recorded in `refused`.
fn remove_keeping_manifold(mesh: &mut TetMesh, groups: Vec<Vec<[usize; 4]>>, refused: &mut Refused, rest_volume: f64) {
    let mut set = TetSet::new(&mesh.tets, mesh.vertices.len());
    let index: HashMap<[usize; 4], usize> = mesh.tets.iter().enumerate().map(|(t, &k)| (k, t)).collect();
    let flat = EXTENSION_VOLUME_FRACTION * rest_volume;
    for group in groups {
        let mut removed: Vec<usize> = group.iter().filter_map(|k| index.get(k).copied()).collect();
        if removed.len() != group.len() || removed.iter().any(|&t| !set.alive[t]) {
            continue;
        }
        removed.iter().for_each(|&t| set.remove(t));
        let mut accepted = false;
        for extension in 0..=PINCH_EXTENSIONS {
            let mut pinched: Vec<usize> = removed.iter().flat_map(|&t| mesh.tets[t]).collect();
            pinched.sort_unstable();
            pinched.dedup();
            pinched.retain(|&v| !set.manifold_at(v));
            if pinched.is_empty() {
                accepted = true;
                break;
            }
            if extension == PINCH_EXTENSIONS {
                break;
            }
            let mut more: Vec<usize> = pinched
                .iter()
                .flat_map(|&v| set.incident[v].iter().copied())
                .filter(|&t| {
                    set.alive[t]
                        && mesh.tets[t].iter().all(|&w| set.on_boundary(w))
                        && set.has_boundary_face(t)
                        && tet_volume_of(&mesh.vertices, mesh.tets[t]) <= flat
                })
                .collect();
            more.sort_unstable();
            more.dedup();
            if more.is_empty() {
                break;
            }
            more.iter().for_each(|&t| set.remove(t));
            removed.extend(more);
        }
        if !accepted {
            removed.iter().for_each(|&t| set.restore(t));
            if let [single] = group[..] {
                refused.tets.insert(single);
            }
        }
    }
    let alive = set.alive;
    let mut t = 0;
    mesh.tets.retain(|_| {
        t += 1;
        alive[t - 1]
    });
    mesh.boundary = boundary_faces(&mesh.tets);
}

/// A set of tetrahedra from which members can be removed and restored, with
/// the boundary known locally round each vertex.
struct TetSet<'a> {
    tets: &'a [[usize; 4]],
    alive: Vec<bool>,
    incident: Vec<Vec<usize>>,
    /// Number of live tetrahedra having each (sorted) face.
    faces: HashMap<[usize; 3], u8>,
}

impl<'a> TetSet<'a> {
    fn new(tets: &'a [[usize; 4]], n_vertices: usize) -> Self {
        let mut faces: HashMap<[usize; 3], u8> = HashMap::with_capacity(2 * tets.len());
        tets.iter().flat_map(|&t| sorted_faces(t)).for_each(|f| *faces.entry(f).or_default() += 1);
        TetSet { tets, alive: vec![true; tets.len()], incident: incident_tets(n_vertices, tets), faces }
    }

    fn remove(&mut self, t: usize) {
        self.alive[t] = false;
        sorted_faces(self.tets[t]).iter().for_each(|f| *self.faces.entry(*f).or_default() -= 1);
    }

    fn restore(&mut self, t: usize) {
        self.alive[t] = true;
        sorted_faces(self.tets[t]).iter().for_each(|f| *self.faces.entry(*f).or_default() += 1);
    }

    fn is_boundary(&self, face: [usize; 3]) -> bool {
        let mut f = face;
        f.sort_unstable();
        self.faces.get(&f) == Some(&1)
    }

    fn has_boundary_face(&self, t: usize) -> bool {
        outward_faces(self.tets[t]).iter().any(|&f| self.is_boundary(f))
    }

    /// Boundary faces at `v`, as `(from, to)` links of its fan (the face
    /// `(v, from, to)` wound outwards).
    fn links_at(&self, v: usize) -> Vec<[usize; 2]> {
        let mut links = Vec::new();
        for &t in self.incident[v].iter().filter(|&&t| self.alive[t]) {
            for f in outward_faces(self.tets[t]) {
                if let Some(k) = f.iter().position(|&w| w == v) {
                    if self.is_boundary(f) {
                        links.push([f[(k + 1) % 3], f[(k + 2) % 3]]);
                    }
                }
            }
        }
        links
    }

    fn on_boundary(&self, v: usize) -> bool {
        !self.links_at(v).is_empty()
    }

    /// Whether the boundary round `v` is one disc (or `v` is interior or
    /// unused): each boundary edge at `v` has exactly two boundary faces and
    /// the faces form a single fan.
    fn manifold_at(&self, v: usize) -> bool {
        let mut links = self.links_at(v);
        if links.is_empty() {
            return true;
        }
        links.sort_unstable();
        let mut to: Vec<usize> = links.iter().map(|l| l[1]).collect();
        to.sort_unstable();
        let unique = |xs: &[usize]| xs.windows(2).all(|w| w[0] != w[1]);
        let from: Vec<usize> = links.iter().map(|l| l[0]).collect();
        if !unique(&from) || !unique(&to) || from != to {
            return false;
        }
        let corners: Vec<[usize; 3]> = links.iter().map(|l| [v, l[0], l[1]]).collect();
        count_link_cycles(&corners) == 1
    }
}

/// A cubic lattice: `cells[a]` cubes of edge `h` along each axis from `origin`.
struct Lattice {
    origin: V3,
    h: f64,
    cells: [usize; 3],
}

impl Lattice {
    /// The lattice centred on the box `[lo, hi]` with one spare cell beyond
    /// each side.
    fn covering(lo: V3, hi: V3, h: f64) -> Result<Self, OrganError> {
        let n: [f64; 3] = std::array::from_fn(|a| ((hi[a] - lo[a]) / h).ceil() + 2.0);
        let cells_total = n[0] * n[1] * n[2];
        if cells_total.is_nan() || cells_total > MAX_LATTICE_CELLS as f64 {
            return Err(OrganError::LatticeTooLarge { spacing_mm: h, cells: cells_total, limit: MAX_LATTICE_CELLS });
        }
        let origin = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]) - 0.5 * n[a] * h);
        Ok(Lattice { origin, h, cells: n.map(|c| c as usize) })
    }

    fn node_position(&self, node: [usize; 3]) -> V3 {
        std::array::from_fn(|a| self.origin[a] + self.h * node[a] as f64)
    }

    /// Key of the Kuhn tetrahedron `t` of cell `(i, j, k)`.
    fn tet_key(&self, [i, j, k]: [usize; 3], t: usize) -> usize {
        6 * (i + self.cells[0] * (j + self.cells[1] * k)) + t
    }

    /// Key of lattice node `(i, j, k)`.
    fn node_key(&self, [i, j, k]: [usize; 3]) -> usize {
        i + (self.cells[0] + 1) * (j + (self.cells[1] + 1) * k)
    }

    fn node_of_key(&self, key: usize) -> [usize; 3] {
        let (nx, ny) = (self.cells[0] + 1, self.cells[1] + 1);
        [key % nx, (key / nx) % ny, key / (nx * ny)]
    }

    /// Node keys of the tetrahedron with key `key`, positively ordered.
    fn tet_nodes(&self, key: usize) -> [usize; 4] {
        let (t, cell) = (key % 6, key / 6);
        let (nx, ny) = (self.cells[0], self.cells[1]);
        let [i, j, k] = [cell % nx, (cell / nx) % ny, cell / (nx * ny)];
        KUHN[t].map(|c| self.node_key([i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)]))
    }

    /// Keys of the (up to 24) lattice tetrahedra that have node `node`.
    fn tets_around(&self, node: usize) -> Vec<usize> {
        let n = self.node_of_key(node);
        let mut out = Vec::with_capacity(24);
        for c in 0..8 {
            let o = [c & 1, (c >> 1) & 1, (c >> 2) & 1];
            if (0..3).any(|a| n[a] < o[a] || n[a] - o[a] >= self.cells[a]) {
                continue;
            }
            let cell = [n[0] - o[0], n[1] - o[1], n[2] - o[2]];
            out.extend((0..6).filter(|&t| KUHN[t].contains(&c)).map(|t| self.tet_key(cell, t)));
        }
        out
    }

    /// Keys of the lattice tetrahedra whose centroids lie inside the surface.
    fn inside_tets(&self, caster: &RayCaster<'_>) -> HashSet<usize> {
        // Centroid of each Kuhn tetrahedron in cell units.
        let centroids: [V3; 6] = KUHN.map(|t| scale(t.iter().fold([0.0; 3], |s, &c| add(s, corner_offset(c))), 0.25));
        let [nx, ny, nz] = self.cells;
        let mut keys = HashSet::new();
        for k in 0..nz {
            for j in 0..ny {
                let rays: [Vec<Crossing>; 6] = std::array::from_fn(|t| {
                    let y = self.origin[1] + self.h * (j as f64 + centroids[t][1]);
                    let z = self.origin[2] + self.h * (k as f64 + centroids[t][2]);
                    caster.crossings(y, z)
                });
                if rays.iter().all(|r| r.is_empty()) {
                    continue;
                }
                for i in 0..nx {
                    for (t, ray) in rays.iter().enumerate() {
                        let x = self.origin[0] + self.h * (i as f64 + centroids[t][0]);
                        if winding_beyond(ray, x) > 0 {
                            keys.insert(self.tet_key([i, j, k], t));
                        }
                    }
                }
            }
        }
        keys
    }

    /// Adds lattice tetrahedra until the boundary of the set is a manifold
    /// surface: the whole ring round each edge shared by four or more
    /// boundary faces, and, round each vertex whose boundary faces form
    /// several fans, the tetrahedra of its star that share a face with a
    /// tetrahedron already there. Adding only ever closes gaps, so this
    /// terminates (the rounds are bounded all the same).
    fn make_manifold(&self, keys: &mut HashSet<usize>) {
        for _ in 0..LATTICE_REPAIR_ROUNDS {
            let tets: Vec<[usize; 4]> = keys.iter().map(|&k| self.tet_nodes(k)).collect();
            let (edges, vertices) = boundary_defects(&boundary_faces(&tets));
            if edges.is_empty() && vertices.is_empty() {
                return;
            }
            let mut add = Vec::new();
            for [a, b] in edges {
                let around_b = self.tets_around(b);
                add.extend(self.tets_around(a).into_iter().filter(|t| around_b.contains(t)));
            }
            for v in vertices {
                let star = self.tets_around(v);
                let faces: HashSet<[usize; 3]> =
                    star.iter().filter(|t| keys.contains(t)).flat_map(|&t| sorted_faces(self.tet_nodes(t))).collect();
                add.extend(
                    star.into_iter()
                        .filter(|t| !keys.contains(t))
                        .filter(|&t| sorted_faces(self.tet_nodes(t)).iter().any(|f| faces.contains(f))),
                );
            }
            keys.extend(add);
        }
    }

    /// Fills enclosed voids: [`Lattice::make_manifold`] can close the mouth
    /// of a pocket, and a cavity would make its walls boundary vertices that
    /// the fit then drags to the outer surface. A cavity is a boundary
    /// component of negative volume; the lattice tetrahedra behind its faces
    /// are flood-filled (face to face, never crossing a kept tetrahedron).
    fn fill_cavities(&self, keys: &mut HashSet<usize>) {
        let tets: Vec<[usize; 4]> = keys.iter().map(|&k| self.tet_nodes(k)).collect();
        let boundary = boundary_faces(&tets);
        let shells = face_components(&boundary);
        let position = |n: usize| self.node_position(self.node_of_key(n));
        let mut fill: HashSet<usize> = HashSet::new();
        for shell in shells {
            let volume: f64 = shell
                .iter()
                .map(|&f| {
                    let [a, b, c] = boundary[f].map(position);
                    dot(a, cross(b, c)) / 6.0
                })
                .sum();
            if volume >= 0.0 {
                continue;
            }
            let mut stack: Vec<usize> = shell.iter().filter_map(|&f| self.tet_across(boundary[f], keys)).collect();
            let mut cavity: HashSet<usize> = HashSet::new();
            while let Some(t) = stack.pop() {
                if keys.contains(&t) || !cavity.insert(t) {
                    continue;
                }
                if cavity.len() > keys.len() {
                    // Not enclosed after all: leave it alone.
                    cavity.clear();
                    break;
                }
                stack.extend(sorted_faces(self.tet_nodes(t)).into_iter().filter_map(|f| self.tet_across(f, &cavity)));
            }
            fill.extend(cavity);
        }
        keys.extend(fill);
    }

    /// The lattice tetrahedron with face `face` (node keys) that is not in
    /// `exclude`, if any.
    fn tet_across(&self, face: [usize; 3], exclude: &HashSet<usize>) -> Option<usize> {
        let (b, c) = (self.tets_around(face[1]), self.tets_around(face[2]));
        self.tets_around(face[0]).into_iter().find(|t| b.contains(t) && c.contains(t) && !exclude.contains(t))
    }

    /// Positions and compact vertex indices of the tetrahedra `keys`, in key
    /// order (so the mesh does not depend on hashing).
    fn compact(&self, keys: &HashSet<usize>) -> (Vec<V3>, Vec<[usize; 4]>) {
        let mut sorted: Vec<usize> = keys.iter().copied().collect();
        sorted.sort_unstable();
        let mut ids: HashMap<usize, usize> = HashMap::new();
        let mut vertices = Vec::new();
        let tets = sorted
            .iter()
            .map(|&key| {
                self.tet_nodes(key).map(|node| {
                    *ids.entry(node).or_insert_with(|| {
                        vertices.push(self.node_position(self.node_of_key(node)));
                        vertices.len() - 1
                    })
                })
            })
            .collect();
        (vertices, tets)
    }
}

/// Connected pieces of a set of triangles (sharing a vertex), as lists of
/// triangle indices.
fn face_components(faces: &[[usize; 3]]) -> Vec<Vec<usize>> {
    let mut by_vertex: HashMap<usize, usize> = HashMap::new();
    let mut parent: Vec<usize> = (0..faces.len()).collect();
    fn root(parent: &mut [usize], mut f: usize) -> usize {
        while parent[f] != f {
            parent[f] = parent[parent[f]];
            f = parent[f];
        }
        f
    }
    for (f, face) in faces.iter().enumerate() {
        for &v in face {
            let other = *by_vertex.entry(v).or_insert(f);
            let (a, b) = (root(&mut parent, f), root(&mut parent, other));
            parent[a] = b;
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for f in 0..faces.len() {
        groups.entry(root(&mut parent, f)).or_default().push(f);
    }
    let mut groups: Vec<Vec<usize>> = groups.into_values().collect();
    groups.sort_unstable();
    groups
}

/// Offset of cube corner `c` (bits x, y, z) in cell units.
pub(super) fn corner_offset(c: usize) -> V3 {
    [(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64]
}
