//! The tetrahedral mesh of an organ's interior and its face topology.

use crate::math::tet_volume_of;

/// A tetrahedral mesh of an organ's interior (units of the surface).
#[derive(Debug, Clone, PartialEq)]
pub struct TetMesh {
    pub vertices: Vec<[f64; 3]>,
    /// Tetrahedra `[a, b, c, d]` with positive signed volume
    /// `(b − a) · ((c − a) × (d − a)) / 6`.
    pub tets: Vec<[usize; 4]>,
    /// Faces used by exactly one tetrahedron, wound counter-clockwise seen
    /// from outside.
    pub boundary: Vec<[usize; 3]>,
}

/// Total (signed) volume of the tetrahedra.
pub fn volume_of(tets: &TetMesh) -> f64 {
    tets.tets.iter().map(|t| tet_volume_of(&tets.vertices, *t)).sum()
}

/// The faces of a positive tetrahedron `[a, b, c, d]`, wound outwards.
pub(super) fn outward_faces([a, b, c, d]: [usize; 4]) -> [[usize; 3]; 4] {
    [[a, c, b], [a, b, d], [a, d, c], [b, c, d]]
}

/// Renumbers the vertices that some tetrahedron uses, dropping the rest.
pub(super) fn drop_unreferenced(mesh: TetMesh) -> TetMesh {
    let mut index = vec![usize::MAX; mesh.vertices.len()];
    let mut vertices = Vec::new();
    for &v in mesh.tets.iter().flatten() {
        if index[v] == usize::MAX {
            index[v] = vertices.len();
            vertices.push(mesh.vertices[v]);
        }
    }
    TetMesh {
        vertices,
        tets: mesh.tets.iter().map(|t| t.map(|v| index[v])).collect(),
        boundary: mesh.boundary.iter().map(|f| f.map(|v| index[v])).collect(),
    }
}

/// The four faces of a tetrahedron with their vertices sorted (identity of a
/// face regardless of winding).
pub(super) fn sorted_faces([a, b, c, d]: [usize; 4]) -> [[usize; 3]; 4] {
    [[a, b, c], [a, b, d], [a, c, d], [b, c, d]].map(|mut f| {
        f.sort_unstable();
        f
    })
}

/// Faces used by exactly one tetrahedron, wound outwards. For a positive
/// tetrahedron `[a, b, c, d]` the outward faces are `acb`, `abd`, `adc`, `bcd`.
pub(super) fn boundary_faces(tets: &[[usize; 4]]) -> Vec<[usize; 3]> {
    let mut faces: Vec<([usize; 3], [usize; 3])> = Vec::with_capacity(4 * tets.len());
    for &[a, b, c, d] in tets {
        for f in outward_faces([a, b, c, d]) {
            let mut key = f;
            key.sort_unstable();
            faces.push((key, f));
        }
    }
    faces.sort_unstable_by_key(|f| f.0);
    faces.chunk_by(|x, y| x.0 == y.0).filter(|g| g.len() == 1).map(|g| g[0].1).collect()
}
