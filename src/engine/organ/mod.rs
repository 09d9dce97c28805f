//! Organ meshes: loading, checking, normalising and tetrahedralising closed
//! organ surfaces, and the project's own bundled default organ (a spleen).
//!
//! The pipeline from a file to a volumetric mesh is:
//! 1. [`load_surface`] reads OBJ, STL or glTF/GLB into a
//!    [`TriMesh`](super::mesh::TriMesh) and welds bit-identical vertices,
//!    because all three formats routinely store one surface as separate
//!    pieces (OBJ groups, STL facets, glTF primitives);
//! 2. [`check_surface`] checks that the triangles bound a solid — closed,
//!    edge- and vertex-manifold, consistently and outwardly wound, without
//!    degenerate triangles — and measures volume, area, box and genus; the
//!    tetrahedralisation relies on exactly these properties;
//! 3. [`normalise`] centres the organ and brings it to a chosen size (files
//!    come in metres, millimetres or arbitrary atlas frames);
//! 4. [`tetrahedralize`] fills it with a body-fitted lattice of tetrahedra
//!    for the interior force field, with the boundary fitted to the surface;
//!    [`graded_tets`] refines that lattice's boundary layer into a capsule
//!    of the engine benchmark's resolution (surface-graded, any closed
//!    surface).
//!
//! [`generate_spleen`] builds the bundled default organ procedurally so that
//! the project ships no third-party anatomy. Units are millimetres wherever a
//! name says `_mm`; the loader keeps the file's units (the caller scales).

use std::path::PathBuf;

mod check;
mod fit;
mod graded;
mod inside;
mod intersect;
mod lattice;
mod load;
mod project;
mod refine;
mod shape;
#[cfg(test)]
mod tests;
mod tet_mesh;

pub use check::{check_surface, normalise, SurfaceReport, MAX_SURFACE_TRIANGLES};
pub use graded::{spleen_tets, SPLEEN_CAPSULE_FREQUENCY};
pub use lattice::tetrahedralize;
pub use load::{
    load_checked_surface, load_organ_surface, load_surface, load_surface_part, reverse_orientation, surface_parts,
};
pub use refine::{graded_tets, BENCHMARK_CAPSULE_NODES};
pub use shape::generate_spleen;
pub use tet_mesh::{volume_of, TetMesh};

/// Why an organ surface could not be loaded, accepted or tetrahedralised.
/// File-level variants name the file; mesh-level variants name the
/// offending vertices, edges or triangles (wrapped in [`OrganError::InFile`]
/// by [`load_checked_surface`]).
#[derive(Debug, thiserror::Error)]
pub enum OrganError {
    #[error("{}: cannot read the file: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: unsupported mesh format {extension:?} (expected obj, stl, glb or gltf)", .path.display())]
    UnsupportedFormat { path: PathBuf, extension: String },
    #[error("{}: cannot parse the mesh: {message}", .path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{}: no part named {part:?} (parts: {})", .path.display(), if parts.is_empty() { "none named".to_string() } else { parts.join(", ") })]
    NoSuchPart { path: PathBuf, part: String, parts: Vec<String> },
    #[error(
        "{}: the whole file is not one closed organ ({whole}) and not exactly one of its parts is; \
         choose one with --part NAME (parts: {})",
        .path.display(),
        parts.join(", ")
    )]
    ChoosePart { path: PathBuf, whole: Box<OrganError>, parts: Vec<String> },
    #[error("{}: the file holds no triangles", .path.display())]
    NoTriangles { path: PathBuf },
    #[error("{}: {source}", .path.display())]
    InFile {
        path: PathBuf,
        #[source]
        source: Box<OrganError>,
    },
    #[error("the mesh is empty ({vertices} vertices, {triangles} triangles)")]
    Empty { vertices: usize, triangles: usize },
    #[error("triangle {triangle} refers to vertex {index} but the mesh has {vertices} vertices")]
    IndexOutOfRange { triangle: usize, index: usize, vertices: usize },
    #[error("vertex {vertex} has a non-finite position {position:?}")]
    NonFinite { vertex: usize, position: [f64; 3] },
    #[error("{count} degenerate triangles (repeated vertex or zero area), e.g. triangle {example_triangle} {nodes:?}")]
    Degenerate { count: usize, example_triangle: usize, nodes: [usize; 3] },
    #[error(
        "the surface is not closed: {boundary_edges} edges belong to one triangle only, e.g. edge {example_edge:?}"
    )]
    NotClosed { boundary_edges: usize, example_edge: [usize; 2] },
    #[error("the surface is not manifold: edge {edge:?} is shared by {faces} triangles")]
    NonManifold { edge: [usize; 2], faces: usize },
    #[error("the surface is not manifold at vertex {vertex}: its triangles form {fans} separate fans")]
    NonManifoldVertex { vertex: usize, fans: usize },
    #[error(
        "inconsistent orientation: {edges} edges are traversed twice in the same direction, e.g. edge {example_edge:?}"
    )]
    InconsistentOrientation { edges: usize, example_edge: [usize; 2] },
    #[error(
        "the surface is inside out: signed volume {volume:e} is not positive (triangles wound clockwise seen \
         from outside; reverse_orientation fixes that)"
    )]
    InsideOut { volume: f64 },
    #[error(
        "the surface is too large: {triangles} triangles, {vertices} vertices (limit {limit} triangles; \
         decimate it first)"
    )]
    TooLarge { triangles: usize, vertices: usize, limit: usize },
    #[error(
        "the surface intersects itself: {pairs} pairs of triangles cross{more}, e.g. triangles {example:?} \
         (vertices {example_nodes:?})"
    )]
    SelfIntersecting { pairs: usize, more: &'static str, example: [usize; 2], example_nodes: [[usize; 3]; 2] },
    #[error("tetrahedralisation: spacing {spacing_mm} mm is not a positive finite length")]
    InvalidSpacing { spacing_mm: f64 },
    #[error("tetrahedralisation: spacing {spacing_mm} mm needs {cells:.3e} lattice cells (limit {limit})")]
    LatticeTooLarge { spacing_mm: f64, cells: f64, limit: usize },
    #[error(
        "tetrahedralisation: no lattice tetrahedron of spacing {spacing_mm} mm has its centroid inside the \
         surface (longest extent {extent_mm} mm; use a finer spacing)"
    )]
    NoTetsInside { spacing_mm: f64, extent_mm: f64 },
    #[error("graded spleen mesh: capsule grid frequency {frequency} must be even and divide 120 (e.g. 10, 12, 20)")]
    InvalidFrequency { frequency: usize },
    #[error("graded spleen mesh: tetrahedron {tet:?} is flat after mapping (frequency too low for the shape)")]
    FlatTetrahedron { tet: [usize; 4] },
    #[error("graded spleen mesh: longest extent {extent_mm} mm is not a positive finite length")]
    InvalidExtent { extent_mm: f64 },
}
