//! Fitting a lattice mesh's boundary to the surface: boundary vertices
//! move onto it, interior vertices relax to make room.

use crate::math::{add, dot, lerp, norm, scale, sub, tet_volume, V3};

use super::inside::SurfaceGrid;
use super::tet_mesh::TetMesh;

/// A boundary vertex may move towards the surface only while every incident
/// tetrahedron keeps at least this fraction of its lattice volume.
pub(super) const MIN_VOLUME_FRACTION: f64 = 0.1;

/// Fractions of the way to the surface tried in turn for each boundary
/// vertex; the first that keeps all incident tetrahedra valid is taken.
pub(super) const FIT_STEPS: [f64; 8] = [1.0, 0.85, 0.7, 0.6, 0.5, 0.35, 0.2, 0.1];

/// Most sweeps of [`fit_boundary`]; later sweeps let vertices blocked by a
/// neighbour's old position finish their move.
const FIT_SWEEPS: usize = 12;

/// A boundary vertex counts as fitted within this fraction of the spacing.
pub(super) const FIT_TOLERANCE: f64 = 0.02;

/// Moves the boundary vertices onto the surface without letting any
/// tetrahedron fall below [`MIN_VOLUME_FRACTION`] of `rest_volume`. Each
/// sweep first moves every boundary vertex towards its closest surface point
/// ([`move_vertex`], then [`slide_to_surface`] if still short of it), then
/// relaxes every interior vertex: towards the mean of its neighbours where
/// that does not lower its smallest tetrahedron (a no-op on the untouched
/// lattice, whose stencil is symmetric), and away from its flattest
/// tetrahedron when that one is nearly flat ([`push_from_flattest`]), so
/// that the layer under a vertex that could not yet move makes room for it.
pub(super) fn fit_boundary(mesh: &mut TetMesh, grid: &SurfaceGrid<'_>, rest_volume: f64) {
    let incident = incident_tets(mesh.vertices.len(), &mesh.tets);
    let neighbours = vertex_neighbours(mesh.vertices.len(), &mesh.tets);
    let mut on_boundary = vec![false; mesh.vertices.len()];
    mesh.boundary.iter().flatten().for_each(|&v| on_boundary[v] = true);
    let (boundary, interior): (Vec<usize>, Vec<usize>) = (0..mesh.vertices.len()).partition(|&v| on_boundary[v]);
    let floor = MIN_VOLUME_FRACTION * rest_volume;
    let spacing = (6.0 * rest_volume).cbrt();
    let settled = 1e-6 * spacing;
    for _ in 0..FIT_SWEEPS {
        let mut largest_move: f64 = 0.0;
        for &v in &boundary {
            let (target, _) = grid.closest(mesh.vertices[v]);
            let moved = move_vertex(mesh, &incident[v], v, target, floor);
            let slid = slide_to_surface(mesh, &incident[v], v, grid, floor, 0.5 * FIT_TOLERANCE * spacing);
            largest_move = largest_move.max(moved).max(slid);
        }
        for &v in &interior {
            let worst = worst_volume(mesh, &incident[v], v, mesh.vertices[v]);
            let sum = neighbours[v].iter().fold([0.0; 3], |s, &w| add(s, mesh.vertices[w]));
            let target = scale(sum, 1.0 / neighbours[v].len() as f64);
            let mut moved = move_vertex(mesh, &incident[v], v, target, worst.min(rest_volume));
            if worst < 2.0 * floor {
                moved = moved.max(push_from_flattest(mesh, &incident[v], v, spacing));
            }
            largest_move = largest_move.max(moved);
        }
        if largest_move < settled {
            break;
        }
    }
}

/// Moves vertex `v` the largest of [`FIT_STEPS`] of the way to `target` that
/// keeps each of its tetrahedra `tets` at volume `floor` or more; returns
/// the distance moved (0 if no step is allowed).
fn move_vertex(mesh: &mut TetMesh, tets: &[usize], v: usize, target: V3, floor: f64) -> f64 {
    let p = mesh.vertices[v];
    if p == target {
        return 0.0;
    }
    let keeps_volume = |q: V3| {
        tets.iter().all(|&t| {
            let c = mesh.tets[t].map(|w| if w == v { q } else { mesh.vertices[w] });
            tet_volume(c[0], c[1], c[2], c[3]) >= floor
        })
    };
    match FIT_STEPS.iter().map(|&s| lerp(p, target, s)).find(|&q| keeps_volume(q)) {
        Some(q) => {
            mesh.vertices[v] = q;
            norm(sub(q, p))
        }
        None => 0.0,
    }
}

/// Brings boundary vertex `v`, if still farther than `tolerance` from the
/// surface, closer by sliding along the tetrahedra that stop it: the move to
/// its closest surface point, less the components that would shrink each
/// blocking tetrahedron (up to three, orthogonalised; a tetrahedron's volume
/// is linear in one vertex, so the projected move cannot shrink it). The
/// largest of [`FIT_STEPS`] of that move that keeps every tetrahedron above
/// `floor` and gets closer to the surface is taken. Returns the distance
/// moved.
fn slide_to_surface(
    mesh: &mut TetMesh,
    tets: &[usize],
    v: usize,
    grid: &SurfaceGrid<'_>,
    floor: f64,
    tolerance: f64,
) -> f64 {
    let p = mesh.vertices[v];
    let (target, distance) = grid.closest(p);
    if distance <= tolerance {
        return 0.0;
    }
    let volume_at = |t: usize, q: V3| {
        let c = mesh.tets[t].map(|w| if w == v { q } else { mesh.vertices[w] });
        tet_volume(c[0], c[1], c[2], c[3])
    };
    let mut d = sub(target, p);
    let mut basis: Vec<V3> = Vec::with_capacity(3);
    while basis.len() < 3 {
        let q = add(p, d);
        let blocking = tets
            .iter()
            .copied()
            .filter(|&t| volume_at(t, q) < floor)
            .min_by(|&a, &b| volume_at(a, q).total_cmp(&volume_at(b, q)));
        let Some(t) = blocking else { break };
        let v0 = volume_at(t, p);
        let mut g: V3 = std::array::from_fn(|i| {
            let mut e = p;
            e[i] += distance;
            (volume_at(t, e) - v0) / distance
        });
        for b in &basis {
            g = sub(g, scale(*b, dot(g, *b)));
        }
        let length = norm(g);
        if length.is_nan() || length <= 1e-12 * norm(d).max(f64::MIN_POSITIVE) {
            break;
        }
        let g = scale(g, 1.0 / length);
        let along = dot(d, g);
        if along < 0.0 {
            d = sub(d, scale(g, along));
        }
        basis.push(g);
    }
    for s in FIT_STEPS {
        let q = add(p, scale(d, s));
        if worst_volume(mesh, tets, v, q) >= floor && grid.closest(q).1 < distance - 0.5 * tolerance {
            mesh.vertices[v] = q;
            return norm(sub(q, p));
        }
    }
    0.0
}

/// Smallest volume among tetrahedra `tets` with vertex `v` placed at `q`.
fn worst_volume(mesh: &TetMesh, tets: &[usize], v: usize, q: V3) -> f64 {
    tets.iter()
        .map(|&t| {
            let c = mesh.tets[t].map(|w| if w == v { q } else { mesh.vertices[w] });
            tet_volume(c[0], c[1], c[2], c[3])
        })
        .fold(f64::INFINITY, f64::min)
}

/// Moves interior vertex `v` away from the opposite face of its flattest
/// tetrahedron, by the largest of a few fractions of the spacing that raises
/// the smallest incident volume. This makes room for a boundary vertex that
/// the flat tetrahedron stops short of the surface. Returns the distance moved.
fn push_from_flattest(mesh: &mut TetMesh, tets: &[usize], v: usize, spacing: f64) -> f64 {
    let p = mesh.vertices[v];
    let volume_at = |t: usize, q: V3| {
        let c = mesh.tets[t].map(|w| if w == v { q } else { mesh.vertices[w] });
        tet_volume(c[0], c[1], c[2], c[3])
    };
    let Some(&flattest) = tets.iter().min_by(|&&a, &&b| volume_at(a, p).total_cmp(&volume_at(b, p))) else {
        return 0.0;
    };
    // The volume is linear in the vertex position: its gradient is exact.
    let v0 = volume_at(flattest, p);
    let gradient: V3 = std::array::from_fn(|i| {
        let mut q = p;
        q[i] += spacing;
        (volume_at(flattest, q) - v0) / spacing
    });
    let length = norm(gradient);
    if length.is_nan() || length <= 0.0 {
        return 0.0;
    }
    let worst = worst_volume(mesh, tets, v, p);
    let direction = scale(gradient, spacing / length);
    for step in [0.25, 0.12, 0.06, 0.03] {
        let q = add(p, scale(direction, step));
        if worst_volume(mesh, tets, v, q) > worst {
            mesh.vertices[v] = q;
            return step * spacing;
        }
    }
    0.0
}

/// For each vertex, the vertices it shares a tetrahedron edge with.
fn vertex_neighbours(n_vertices: usize, tets: &[[usize; 4]]) -> Vec<Vec<usize>> {
    let mut neighbours = vec![Vec::new(); n_vertices];
    for tet in tets {
        for &a in tet {
            neighbours[a].extend(tet.iter().filter(|&&b| b != a));
        }
    }
    for n in &mut neighbours {
        n.sort_unstable();
        n.dedup();
    }
    neighbours
}

/// For each vertex, the tetrahedra that use it.
pub(super) fn incident_tets(n_vertices: usize, tets: &[[usize; 4]]) -> Vec<Vec<usize>> {
    let mut incident = vec![Vec::new(); n_vertices];
    for (t, tet) in tets.iter().enumerate() {
        tet.iter().for_each(|&v| incident[v].push(t));
    }
    incident
}
