//! Organ meshes: loading, checking, normalising and tetrahedralising closed
//! organ surfaces, and the project's own bundled default organ (a spleen).
//!
//! The pipeline from a file to a volumetric mesh is:
//! 1. [`load_surface`] reads OBJ, STL or glTF/GLB into a [`TriMesh`] and welds
//!    bit-identical vertices, because all three formats routinely store one
//!    surface as separate pieces (OBJ groups, STL facets, glTF primitives);
//! 2. [`check_surface`] checks that the triangles bound a solid — closed,
//!    edge- and vertex-manifold, consistently and outwardly wound, without
//!    degenerate triangles — and measures volume, area, box and genus; the
//!    tetrahedralisation relies on exactly these properties;
//! 3. [`normalise`] centres the organ and brings it to a chosen size (files
//!    come in metres, millimetres or arbitrary atlas frames);
//! 4. [`tetrahedralize`] fills it with a body-fitted lattice of tetrahedra
//!    for the interior force field, with the boundary fitted to the surface.
//!
//! [`generate_spleen`] builds the bundled default organ procedurally so that
//! the project ships no third-party anatomy. Units are millimetres wherever a
//! name says `_mm`; the loader keeps the file's units (the caller scales).

use std::collections::{HashMap, HashSet};
use std::io::Cursor;
use std::path::{Path, PathBuf};

use super::mesh::TriMesh;

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn lerp(a: V3, b: V3, t: f64) -> V3 {
    add(a, scale(sub(b, a), t))
}

/// Signed volume of the tetrahedron `(a, b, c, d)`: positive when `d` lies on
/// the side of triangle `(a, b, c)` that its counter-clockwise normal faces.
fn tet_volume(a: V3, b: V3, c: V3, d: V3) -> f64 {
    dot(sub(b, a), cross(sub(c, a), sub(d, a))) / 6.0
}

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

// ---------------------------------------------------------------------------
// Loading
// ---------------------------------------------------------------------------

/// The reader a file extension selects.
#[derive(Debug, Clone, Copy)]
enum Format {
    Obj,
    Stl,
    Gltf,
}

fn format_of(path: &Path) -> Result<Format, OrganError> {
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    match extension.as_str() {
        "obj" => Ok(Format::Obj),
        "stl" => Ok(Format::Stl),
        "glb" | "gltf" => Ok(Format::Gltf),
        _ => Err(OrganError::UnsupportedFormat { path: path.to_path_buf(), extension }),
    }
}

/// Triangles as a reader produced them: vertices not yet welded.
#[derive(Debug, Default)]
struct Soup {
    vertices: Vec<V3>,
    triangles: Vec<[usize; 3]>,
}

impl Soup {
    /// Appends triangles of a piece whose `n` vertices were just pushed at
    /// `base`, refusing indices that point outside the piece.
    fn push_piece(&mut self, base: usize, n: usize, triangles: &[[usize; 3]], piece: &str) -> Result<(), String> {
        for t in triangles {
            if let Some(bad) = t.iter().find(|&&i| i >= n) {
                return Err(format!("{piece}: a face refers to vertex {bad} of {n}"));
            }
            self.triangles.push(t.map(|i| base + i));
        }
        Ok(())
    }
}

/// Reads a surface mesh, in the file's own units, from an OBJ (all objects
/// and groups, polygons fan-triangulated), STL (ASCII or binary) or glTF
/// file (`.glb`, or `.gltf` with its buffers in files beside it or in base64
/// `data:` URIs; all triangle, strip and fan primitives of the default
/// scene's nodes with their transforms applied, or of all meshes if the file
/// has no scene). Vertices with bit-identical positions are welded, which
/// rejoins pieces that the formats store separately; nothing is moved.
/// The result is not checked: see [`check_surface`] / [`load_checked_surface`].
pub fn load_surface(path: &Path) -> Result<TriMesh, OrganError> {
    let format = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|source| OrganError::Io { path: path.to_path_buf(), source })?;
    let parse = |message: String| OrganError::Parse { path: path.to_path_buf(), message };
    let soup = match format {
        Format::Obj => read_obj(&bytes).map_err(parse)?,
        Format::Stl => read_stl(&bytes).map_err(parse)?,
        Format::Gltf => read_gltf(&bytes, path.parent().unwrap_or(Path::new(""))).map_err(parse)?,
    };
    if soup.triangles.is_empty() {
        return Err(OrganError::NoTriangles { path: path.to_path_buf() });
    }
    Ok(weld(soup))
}

/// [`load_surface`] followed by [`check_surface`], with a failed check
/// wrapped in [`OrganError::InFile`] so that the message names the file.
pub fn load_checked_surface(path: &Path) -> Result<(TriMesh, SurfaceReport), OrganError> {
    let mesh = load_surface(path)?;
    match check_surface(&mesh) {
        Ok(report) => Ok((mesh, report)),
        Err(e) => Err(OrganError::InFile { path: path.to_path_buf(), source: Box::new(e) }),
    }
}

fn read_obj(bytes: &[u8]) -> Result<Soup, String> {
    let options =
        tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    // Materials are irrelevant to mechanics: a missing .mtl is not an error.
    let (models, _materials) =
        tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_: &Path| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| e.to_string())?;
    let mut soup = Soup::default();
    for model in &models {
        let base = soup.vertices.len();
        let positions = &model.mesh.positions;
        soup.vertices.extend(positions.chunks_exact(3).map(|p| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])]));
        let triangles: Vec<[usize; 3]> =
            model.mesh.indices.chunks_exact(3).map(|t| [t[0] as usize, t[1] as usize, t[2] as usize]).collect();
        soup.push_piece(base, positions.len() / 3, &triangles, &format!("object {:?}", model.name))?;
    }
    Ok(soup)
}

fn read_stl(bytes: &[u8]) -> Result<Soup, String> {
    let mesh = stl_io::read_stl(&mut Cursor::new(bytes)).map_err(|e| e.to_string())?;
    let mut soup = Soup { vertices: mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect(), triangles: Vec::new() };
    let triangles: Vec<[usize; 3]> = mesh.faces.iter().map(|f| f.vertices).collect();
    soup.push_piece(0, mesh.vertices.len(), &triangles, "STL")?;
    Ok(soup)
}

/// Column-major 4×4 matrix, as glTF stores node transforms.
type M4 = [[f64; 4]; 4];

const IDENTITY: M4 = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];

fn mat_mul(a: &M4, b: &M4) -> M4 {
    let mut m = [[0.0; 4]; 4];
    for (c, col) in m.iter_mut().enumerate() {
        for (r, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][r] * b[c][k]).sum();
        }
    }
    m
}

fn mat_apply(m: &M4, p: V3) -> V3 {
    let mut q = [m[3][0], m[3][1], m[3][2]];
    for (c, pc) in p.iter().enumerate() {
        for (r, qr) in q.iter_mut().enumerate() {
            *qr += m[c][r] * pc;
        }
    }
    q
}

/// Whether the transform mirrors space, which reverses triangle winding.
fn mat_mirrors(m: &M4) -> bool {
    let col = |c: usize| [m[c][0], m[c][1], m[c][2]];
    dot(col(0), cross(col(1), col(2))) < 0.0
}

/// Deepest node hierarchy accepted; deeper usually means a cyclic file.
const MAX_NODE_DEPTH: usize = 64;

fn read_gltf(bytes: &[u8], dir: &Path) -> Result<Soup, String> {
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| e.to_string())?;
    let external = external_buffers(&gltf, dir)?;
    let external: Vec<Option<&[u8]>> = external.iter().map(|b| b.as_deref()).collect();
    let external = external.as_slice();
    let blob: Option<&[u8]> = gltf.blob.as_deref();
    let get = move |buffer: gltf::Buffer<'_>| match buffer.source() {
        gltf::buffer::Source::Bin => blob,
        gltf::buffer::Source::Uri(_) => external.get(buffer.index()).copied().flatten(),
    };

    // (mesh, world transform) pairs: the default scene's node tree, or every
    // mesh untransformed when the file has no scene.
    let mut instances: Vec<(gltf::Mesh<'_>, M4)> = Vec::new();
    match gltf.default_scene().or_else(|| gltf.scenes().next()) {
        Some(scene) => {
            let mut stack: Vec<(gltf::Node<'_>, M4, usize)> = scene.nodes().map(|n| (n, IDENTITY, 0)).collect();
            while let Some((node, parent, depth)) = stack.pop() {
                if depth > MAX_NODE_DEPTH {
                    return Err(format!("node hierarchy deeper than {MAX_NODE_DEPTH} (cyclic?)"));
                }
                let local = node.transform().matrix().map(|c| c.map(f64::from));
                let world = mat_mul(&parent, &local);
                if let Some(mesh) = node.mesh() {
                    instances.push((mesh, world));
                }
                stack.extend(node.children().map(|c| (c, world, depth + 1)));
            }
        }
        None => instances.extend(gltf.meshes().map(|m| (m, IDENTITY))),
    }

    let mut soup = Soup::default();
    for (mesh, world) in &instances {
        let mirrors = mat_mirrors(world);
        for primitive in mesh.primitives() {
            let mode = primitive.mode();
            let reader = primitive.reader(get);
            let Some(positions) = reader.read_positions() else { continue };
            let base = soup.vertices.len();
            soup.vertices.extend(positions.map(|p| mat_apply(world, p.map(f64::from))));
            let n = soup.vertices.len() - base;
            let indices: Vec<usize> = match reader.read_indices() {
                Some(indices) => indices.into_u32().map(|i| i as usize).collect(),
                None => (0..n).collect(),
            };
            let Some(mut triangles) = assemble_triangles(mode, &indices) else { continue };
            if mirrors {
                triangles.iter_mut().for_each(|t| t.swap(1, 2));
            }
            let piece = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            soup.push_piece(base, n, &triangles, &piece)?;
        }
    }
    Ok(soup)
}

/// Triangles of a glTF primitive in the winding the specification defines
/// for each topology; `None` for points and lines.
fn assemble_triangles(mode: gltf::mesh::Mode, idx: &[usize]) -> Option<Vec<[usize; 3]>> {
    use gltf::mesh::Mode;
    let n = idx.len();
    Some(match mode {
        Mode::Triangles => idx.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        Mode::TriangleStrip => (0..n.saturating_sub(2))
            .map(|i| if i % 2 == 0 { [idx[i], idx[i + 1], idx[i + 2]] } else { [idx[i], idx[i + 2], idx[i + 1]] })
            .collect(),
        Mode::TriangleFan => (1..n.saturating_sub(1)).map(|i| [idx[0], idx[i], idx[i + 1]]).collect(),
        _ => return None,
    })
}

/// Contents of the buffers that live outside the GLB blob, by buffer index.
fn external_buffers(gltf: &gltf::Gltf, dir: &Path) -> Result<Vec<Option<Vec<u8>>>, String> {
    gltf.buffers()
        .map(|buffer| match buffer.source() {
            gltf::buffer::Source::Bin => Ok(None),
            gltf::buffer::Source::Uri(uri) => {
                let data = if let Some(rest) = uri.strip_prefix("data:") {
                    let (_, payload) = rest
                        .split_once(";base64,")
                        .ok_or_else(|| format!("buffer {}: only base64 data URIs are supported", buffer.index()))?;
                    decode_base64(payload).ok_or_else(|| format!("buffer {}: invalid base64", buffer.index()))?
                } else {
                    let file = dir.join(uri);
                    std::fs::read(&file).map_err(|e| format!("buffer {}: {}: {e}", buffer.index(), file.display()))?
                };
                if data.len() < buffer.length() {
                    return Err(format!(
                        "buffer {}: {} bytes, expected {}",
                        buffer.index(),
                        data.len(),
                        buffer.length()
                    ));
                }
                Ok(Some(data))
            }
        })
        .collect()
}

/// Standard base64 (RFC 4648, padding optional), enough for glTF data URIs.
fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let value = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let digits = text.trim_end_matches('=').as_bytes();
    let mut out = Vec::with_capacity(digits.len() * 3 / 4);
    for chunk in digits.chunks(4) {
        if chunk.len() == 1 {
            return None;
        }
        let mut acc = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            acc |= value(c)? << (18 - 6 * k);
        }
        let bytes = acc.to_be_bytes();
        out.extend_from_slice(&bytes[1..chunk.len()]);
    }
    Some(out)
}

/// Merges vertices with bit-identical coordinates (−0 counts as +0). Exact
/// equality is deliberate: pieces of one surface share their seam vertices
/// exactly, and a tolerance would silently fuse genuinely distinct vertices
/// of fine meshes. Unreferenced input vertices are dropped.
fn weld(soup: Soup) -> TriMesh {
    let mut index: HashMap<[u64; 3], usize> = HashMap::with_capacity(soup.vertices.len());
    let mut vertices = Vec::new();
    let mut remap = vec![usize::MAX; soup.vertices.len()];
    let mut weld_one = |i: usize| -> usize {
        if remap[i] == usize::MAX {
            let p = soup.vertices[i];
            let key = p.map(|c| (c + 0.0).to_bits());
            remap[i] = *index.entry(key).or_insert_with(|| {
                vertices.push(p);
                vertices.len() - 1
            });
        }
        remap[i]
    };
    let triangles = soup.triangles.iter().map(|t| t.map(&mut weld_one)).collect();
    TriMesh { vertices, triangles }
}

/// Reverses the winding of every triangle (turns an inside-out surface,
/// [`OrganError::InsideOut`], the right way round).
pub fn reverse_orientation(mesh: &mut TriMesh) {
    mesh.triangles.iter_mut().for_each(|t| t.swap(1, 2));
}

// ---------------------------------------------------------------------------
// Checking and measuring
// ---------------------------------------------------------------------------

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

/// Checks that `mesh` bounds a solid and measures it. The checks, in the
/// order they are reported: not empty; indices in range; finite positions;
/// no degenerate triangle (repeated vertex, or area below 1e-12 of its
/// longest edge squared); every edge shared by at most two triangles
/// (manifold) and by at least two (closed); each edge traversed once in
/// each direction (consistent winding); the triangles round every vertex
/// forming a single fan (vertex-manifold, so the Euler characteristic gives
/// the genus); positive signed volume (outward winding). Self-intersections
/// are not detected. Unreferenced vertices are allowed and ignored.
pub fn check_surface(mesh: &TriMesh) -> Result<SurfaceReport, OrganError> {
    if mesh.vertices.is_empty() || mesh.triangles.is_empty() {
        return Err(OrganError::Empty { vertices: mesh.vertices.len(), triangles: mesh.triangles.len() });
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
fn boundary_defects(boundary: &[[usize; 3]]) -> (Vec<[usize; 2]>, Vec<usize>) {
    let edges: Vec<[usize; 2]> = edge_uses(boundary).into_iter().filter(|e| e.faces > 2).map(|e| e.edge).collect();
    if !edges.is_empty() {
        return (edges, Vec::new());
    }
    let vertices = vertex_fans(boundary).into_iter().filter(|&(_, fans)| fans > 1).map(|(v, _)| v).collect();
    (edges, vertices)
}

/// Cycles of the `from → to` links of one vertex's corners (sorted by `from`).
fn count_link_cycles(corners: &[[usize; 3]]) -> usize {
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

fn bounding_box(points: impl IntoIterator<Item = V3>) -> Option<(V3, V3)> {
    let mut points = points.into_iter();
    let first = points.next()?;
    Some(points.fold((first, first), |(lo, hi), p| {
        (std::array::from_fn(|i| lo[i].min(p[i])), std::array::from_fn(|i| hi[i].max(p[i])))
    }))
}

/// Signed volume (divergence theorem, relative to `centre` to keep the sum
/// well conditioned far from the origin) and area.
fn volume_and_area(mesh: &TriMesh, centre: V3) -> (f64, f64) {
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

// ---------------------------------------------------------------------------
// The bundled spleen
// ---------------------------------------------------------------------------

/// Half-length along x before bending (mm): the organ is 110 mm long.
const SPLEEN_HALF_LENGTH: f64 = 55.0;
/// Half-width along y at mid-length (mm).
const SPLEEN_HALF_WIDTH: f64 = 34.0;
/// Width grows linearly by this fraction towards the +x pole, which makes
/// the poles unequal as in the real organ (one broad, one narrow).
const SPLEEN_WIDTH_TAPER: f64 = 0.15;
/// Half-thickness along z before bending (mm).
const SPLEEN_HALF_THICKNESS: f64 = 18.0;
/// Rise of the mid-length over the poles along z (mm): the crescent that
/// makes the diaphragmatic (+z) face convex and the visceral (−z) face
/// concave, as the organ wraps round the stomach under the diaphragm.
const SPLEEN_ARCH: f64 = 14.0;
/// Bow of the mid-length along y (mm): the bean outline in plan, with the
/// notched border on the −y side.
const SPLEEN_BEAN: f64 = 10.0;
/// Depth of the hilum groove in the visceral face at its centre (mm).
const HILUM_DEPTH: f64 = 9.0;
/// Gaussian half-width of the hilum groove across the organ (mm).
const HILUM_HALF_WIDTH: f64 = 9.0;
/// Length scale of the groove's `exp(−(x/L)⁴)` window along the organ (mm).
const HILUM_HALF_LENGTH: f64 = 30.0;

/// The project's bundled default organ: a spleen about 110 mm long (x),
/// 70 mm wide (y) and 40 mm thick (z), with its bounding box centred at the
/// origin, in millimetres, closed, manifold, genus 0 and outward wound.
///
/// Construction: an icosphere of subdivision level `resolution` (clamped to
/// 1..=7; level `L` has `20·4^L` triangles, level 4 = 5,120 is a good
/// default) — chosen over a UV sphere for its even triangles without polar
/// fans — mapped point by point through a sequence of smooth maps, each a
/// bijection of space, so that the surface can neither fold nor
/// self-intersect:
/// 1. the ellipsoid `(55 s, 34 (1 + 0.15 s) u_y, 18 u_z)` with `s = u_x`,
///    slightly broader towards the +x pole;
/// 2. the hilum: each vertical column near the mid-line `y = 0` is squeezed
///    upwards by `9 g (1 − z/18)/2` mm, `g = exp(−(y/9)²) exp(−(x/30)⁴)`,
///    which raises the visceral (−z) face by up to 9 mm along a groove about
///    60 mm long and leaves the diaphragmatic (+z) face untouched (the
///    column map stays monotonic because the squeeze is under 2·18 mm);
/// 3. the crescent: `z += 14 (1 − s²)`, arching the organ so its visceral
///    face is concave along its length;
/// 4. the bean outline: `y += 10 (1 − s²)`, bowing it in plan.
///
/// The groove and the crescent are applied before the plan bend so that they
/// follow the curved body. The hilum is the concave groove along the middle
/// of the lower (−z) face.
pub fn generate_spleen(resolution: usize) -> TriMesh {
    let mut mesh = icosphere(resolution.clamp(1, 7));
    for v in &mut mesh.vertices {
        *v = spleen_point(*v);
    }
    normalise(&mut mesh, None);
    mesh
}

/// Image of the unit-sphere point `u` on the spleen (see [`generate_spleen`]).
fn spleen_point(u: V3) -> V3 {
    let s = u[0];
    let x = SPLEEN_HALF_LENGTH * s;
    let y = SPLEEN_HALF_WIDTH * (1.0 + SPLEEN_WIDTH_TAPER * s) * u[1];
    let mut z = SPLEEN_HALF_THICKNESS * u[2];
    let groove = (-(y / HILUM_HALF_WIDTH).powi(2)).exp() * (-(x / HILUM_HALF_LENGTH).powi(4)).exp();
    z += HILUM_DEPTH * groove * (1.0 - z / SPLEEN_HALF_THICKNESS) / 2.0;
    let bend = 1.0 - s * s;
    [x, y + SPLEEN_BEAN * bend, z + SPLEEN_ARCH * bend]
}

/// The unit icosahedron: 12 corners on the unit sphere, 20 faces wound outwards.
fn icosahedron() -> (Vec<V3>, Vec<[usize; 3]>) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let corners: [V3; 12] = [
        [-1.0, t, 0.0],
        [1.0, t, 0.0],
        [-1.0, -t, 0.0],
        [1.0, -t, 0.0],
        [0.0, -1.0, t],
        [0.0, 1.0, t],
        [0.0, -1.0, -t],
        [0.0, 1.0, -t],
        [t, 0.0, -1.0],
        [t, 0.0, 1.0],
        [-t, 0.0, -1.0],
        [-t, 0.0, 1.0],
    ];
    let vertices: Vec<V3> = corners.iter().map(|&p| scale(p, 1.0 / norm(p))).collect();
    let triangles: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    (vertices, triangles)
}

/// Unit icosphere: the icosahedron with each triangle split into four
/// `level` times, new vertices pushed onto the sphere. Wound outwards.
fn icosphere(level: usize) -> TriMesh {
    let (mut vertices, mut triangles) = icosahedron();
    for _ in 0..level {
        let mut midpoints: HashMap<(usize, usize), usize> = HashMap::new();
        let mut mid = |a: usize, b: usize, vertices: &mut Vec<V3>| -> usize {
            *midpoints.entry((a.min(b), a.max(b))).or_insert_with(|| {
                let m = add(vertices[a], vertices[b]);
                vertices.push(scale(m, 1.0 / norm(m)));
                vertices.len() - 1
            })
        };
        let mut next = Vec::with_capacity(4 * triangles.len());
        for &[a, b, c] in &triangles {
            let (ab, bc, ca) = (mid(a, b, &mut vertices), mid(b, c, &mut vertices), mid(c, a, &mut vertices));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        triangles = next;
    }
    TriMesh { vertices, triangles }
}

// ---------------------------------------------------------------------------
// Spatial queries on a surface
// ---------------------------------------------------------------------------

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
struct RayCaster<'a> {
    mesh: &'a TriMesh,
    lo: [f64; 2],
    cell: [f64; 2],
    dims: [usize; 2],
    start: Vec<usize>,
    items: Vec<usize>,
}

/// A surface crossing on a +x ray: its x and +1 (leaving) or −1 (entering).
type Crossing = (f64, i32);

impl<'a> RayCaster<'a> {
    fn new(mesh: &'a TriMesh) -> Self {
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
    fn crossings(&self, y: f64, z: f64) -> Vec<Crossing> {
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
    fn winding(&self, p: V3) -> i32 {
        winding_beyond(&self.crossings(p[1], p[2]), p[0])
    }
}

/// Sum of the signs of the crossings beyond `x` on a sorted crossing list.
fn winding_beyond(crossings: &[Crossing], x: f64) -> i32 {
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
struct SurfaceGrid<'a> {
    mesh: &'a TriMesh,
    lo: V3,
    cell: f64,
    dims: [usize; 3],
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<'a> SurfaceGrid<'a> {
    fn new(mesh: &'a TriMesh) -> Self {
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
    fn closest(&self, p: V3) -> (V3, f64) {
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
fn closest_on_triangle(p: V3, [a, b, c]: [V3; 3]) -> V3 {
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

// ---------------------------------------------------------------------------
// Tetrahedralisation
// ---------------------------------------------------------------------------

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
    tets.tets.iter().map(|t| tet_volume_in(&tets.vertices, *t)).sum()
}

fn tet_volume_in(vertices: &[V3], t: [usize; 4]) -> f64 {
    tet_volume(vertices[t[0]], vertices[t[1]], vertices[t[2]], vertices[t[3]])
}

// ---------------------------------------------------------------------------
// Surface-graded tetrahedralisation of the bundled spleen
// ---------------------------------------------------------------------------

/// Common denominator of the geodesic-grid weights: every grid frequency
/// used must divide it, so that one point of space has one key whatever the
/// frequency of the grid it belongs to.
const GRID_DENOMINATOR: usize = 120;

/// A point of a geodesic grid on the icosahedron, as integer barycentric
/// weights (summing to [`GRID_DENOMINATOR`]) on icosahedron corners, sorted
/// by corner: the same point on two faces or two frequencies has one key.
type GridKey = [(usize, usize); 3];

fn grid_key(corners: [usize; 3], weights: [usize; 3], frequency: usize) -> GridKey {
    let scale = GRID_DENOMINATOR / frequency;
    let mut key = [(usize::MAX, 0); 3];
    for (k, (&c, &w)) in corners.iter().zip(&weights).enumerate() {
        key[k] = if w == 0 { (usize::MAX, 0) } else { (c, w * scale) };
    }
    key.sort_unstable();
    key
}

/// One shell of the graded mesh: a geodesic grid of `frequency` on the
/// sphere of radius `radius` (ball coordinates).
struct Shell {
    frequency: usize,
    radius: f64,
}

/// Nodes of the ball mesh being built: ball-space positions, one per (shell,
/// grid point).
struct BallNodes {
    positions: Vec<V3>,
    index: HashMap<(usize, GridKey), usize>,
}

impl BallNodes {
    /// The node of shell number `index` at grid point `(i, j)` of the
    /// shell's frequency `f` on face `corners` (weights `(f − i − j, i, j)`
    /// on the face's corners).
    fn node(&mut self, index: usize, shell: &Shell, ico: &[V3], corners: [usize; 3], (i, j): (usize, usize)) -> usize {
        let (f, radius) = (shell.frequency, shell.radius);
        let key = grid_key(corners, [f - i - j, i, j], f);
        *self.index.entry((index, key)).or_insert_with(|| {
            let (a, b, c) = (ico[corners[0]], ico[corners[1]], ico[corners[2]]);
            let (wa, wb, wc) = ((f - i - j) as f64, i as f64, j as f64);
            let p = scale(add(add(scale(a, wa), scale(b, wb)), scale(c, wc)), 1.0 / f as f64);
            self.positions.push(scale(p, radius / norm(p)));
            self.positions.len() - 1
        })
    }
}

/// The triangles of the frequency-`f` grid on one face, as `(i, j)` index
/// triples, wound like the face.
fn grid_triangles(f: usize) -> Vec<[(usize, usize); 3]> {
    let mut out = Vec::with_capacity(f * f);
    for i in 0..f {
        for j in 0..f - i {
            out.push([(i, j), (i + 1, j), (i, j + 1)]);
            if i + j + 2 <= f {
                out.push([(i + 1, j), (i + 1, j + 1), (i, j + 1)]);
            }
        }
    }
    out
}

/// Positively oriented copy of `t` (two nodes swapped if needed); `None`
/// when it is flat.
fn oriented(t: [usize; 4], x: &[V3]) -> Option<[usize; 4]> {
    let v = tet_volume_in(x, t);
    if v > 0.0 {
        Some(t)
    } else if v < 0.0 {
        Some([t[0], t[2], t[1], t[3]])
    } else {
        None
    }
}

/// Frequency of the bundled spleen's capsule grid in [`spleen_tets`]:
/// `10 f² + 2` = 1,002 capsule nodes.
pub const SPLEEN_CAPSULE_FREQUENCY: usize = 10;

/// A tetrahedral mesh of the bundled spleen graded towards its surface:
/// fine at the capsule, coarse inside, conforming throughout.
///
/// Why: on a uniform lattice the capsule resolution costs volume elements
/// cubically (a capsule of 1,000 nodes needs ~8,000 tetrahedra and ~2,000
/// nodes), while the mechanics that must be resolved finely — the capsule
/// membrane and contact — live on the surface. The bundled organ is the
/// image of the unit ball under the smooth bijection of space behind
/// [`generate_spleen`], so a graded mesh of the ball maps to one of the organ:
/// * the capsule is the geodesic grid of `frequency` on the unit sphere
///   (the icosahedron's faces divided `frequency` times; `10 f² + 2` nodes),
///   `frequency` a multiple of 2 dividing 120 (e.g. 10, 12, 20);
/// * below it a shell of half the frequency at radius `1 − 1.6 h` (`h` the
///   capsule's mean edge on the unit sphere): each coarse triangle and the
///   four fine ones above it bound a transition prism, cut into 7 tetrahedra
///   without new nodes (three corner tetrahedra and an octahedron split
///   along its shortest diagonal); the prisms' side faces are cut from the
///   edge midpoint, a rule symmetric in the edge's ends, so neighbours
///   conform;
/// * the core: every triangle of that inner shell coned to the centre.
///
/// The result is mapped by `spleen_point`, centred and scaled as
/// [`generate_spleen`] + [`normalise`] to `longest_extent_mm`, and checked:
/// every tetrahedron positive, the boundary a closed manifold made of the
/// capsule grid. The resulting capsule is finer than a lattice's at equal
/// tetrahedron count; loaded organs keep [`tetrahedralize`].
pub fn spleen_tets(frequency: usize, longest_extent_mm: f64) -> Result<TetMesh, OrganError> {
    if frequency < 2 || !frequency.is_multiple_of(2) || !GRID_DENOMINATOR.is_multiple_of(frequency) {
        return Err(OrganError::InvalidFrequency { frequency });
    }
    if !(longest_extent_mm.is_finite() && longest_extent_mm > 0.0) {
        return Err(OrganError::InvalidExtent { extent_mm: longest_extent_mm });
    }
    let (ico, faces) = icosahedron();
    let edge = norm(sub(ico[faces[0][0]], ico[faces[0][1]])) / frequency as f64;
    let shells = [Shell { frequency, radius: 1.0 }, Shell { frequency: frequency / 2, radius: 1.0 - 1.6 * edge }];
    let mut nodes = BallNodes { positions: vec![], index: HashMap::new() };
    let mut tets = vec![];
    // Transition prisms between shell 0 (fine) and shell 1 (coarse).
    let g = shells[1].frequency;
    for &face in &faces {
        for tri in grid_triangles(g) {
            let coarse = tri.map(|ij| nodes.node(1, &shells[1], &ico, face, ij));
            let fine = |nodes: &mut BallNodes, ij: (usize, usize)| nodes.node(0, &shells[0], &ico, face, ij);
            let [ta, tb, tc] = tri.map(|(i, j)| (2 * i, 2 * j));
            let mid = |p: (usize, usize), q: (usize, usize)| ((p.0 + q.0) / 2, (p.1 + q.1) / 2);
            let (a, b, c) = (fine(&mut nodes, ta), fine(&mut nodes, tb), fine(&mut nodes, tc));
            let (p, q, s) =
                (fine(&mut nodes, mid(ta, tb)), fine(&mut nodes, mid(tb, tc)), fine(&mut nodes, mid(tc, ta)));
            let [ca, cb, cc] = coarse;
            tets.extend([[a, p, s, ca], [b, q, p, cb], [c, s, q, cc]]);
            // The octahedron p q s / A B C, split along its shortest diagonal.
            let x = &nodes.positions;
            let diagonals = [(p, cc, [q, s, ca, cb]), (q, ca, [s, p, cb, cc]), (s, cb, [p, q, cc, ca])];
            let (u, v, ring) = diagonals
                .into_iter()
                .min_by(|d, e| norm(sub(x[d.0], x[d.1])).total_cmp(&norm(sub(x[e.0], x[e.1]))))
                .expect("three diagonals");
            for k in 0..4 {
                tets.push([u, v, ring[k], ring[(k + 1) % 4]]);
            }
        }
    }
    // The core: the inner shell's triangles coned to the centre.
    let centre = nodes.positions.len();
    nodes.positions.push([0.0; 3]);
    for &face in &faces {
        for tri in grid_triangles(g) {
            let [a, b, c] = tri.map(|ij| nodes.node(1, &shells[1], &ico, face, ij));
            tets.push([a, b, c, centre]);
        }
    }
    // Into the organ.
    let mut x: Vec<V3> = nodes.positions.iter().map(|&p| spleen_point(p)).collect();
    let outer: Vec<usize> = nodes.index.iter().filter(|(k, _)| k.0 == 0).map(|(_, &n)| n).collect();
    let (lo, hi) = bounding_box(outer.iter().map(|&n| x[n])).expect("capsule nodes");
    let centre_mm: V3 = std::array::from_fn(|a| 0.5 * (lo[a] + hi[a]));
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f64::max);
    let factor = longest_extent_mm / extent;
    for p in &mut x {
        *p = scale(sub(*p, centre_mm), factor);
    }
    // Orientation is decided in the ball, where the construction is valid;
    // the map must keep every tetrahedron positive (else it folded one).
    let ball = &nodes.positions;
    let tets = tets
        .into_iter()
        .map(|t| {
            oriented(t, ball).filter(|&t| tet_volume_in(&x, t) > 0.0).ok_or(OrganError::FlatTetrahedron { tet: t })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let boundary = boundary_faces(&tets);
    Ok(TetMesh { vertices: x, tets, boundary })
}

/// Largest lattice accepted (cells of the bounding box), so that a spacing
/// typed in the wrong unit fails fast instead of exhausting memory.
const MAX_LATTICE_CELLS: usize = 50_000_000;

/// A boundary vertex may move towards the surface only while every incident
/// tetrahedron keeps at least this fraction of its lattice volume.
const MIN_VOLUME_FRACTION: f64 = 0.1;

/// Fractions of the way to the surface tried in turn for each boundary
/// vertex; the first that keeps all incident tetrahedra valid is taken.
const FIT_STEPS: [f64; 8] = [1.0, 0.85, 0.7, 0.6, 0.5, 0.35, 0.2, 0.1];

/// Most sweeps of [`fit_boundary`]; later sweeps let vertices blocked by a
/// neighbour's old position finish their move.
const FIT_SWEEPS: usize = 12;

/// A boundary vertex counts as fitted within this fraction of the spacing.
const FIT_TOLERANCE: f64 = 0.02;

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
const KUHN: [[usize; 4]; 6] = [[0, 1, 3, 7], [0, 1, 7, 5], [0, 2, 7, 3], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 7, 6]];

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
            .filter(|&t| on_surface(t) && tet_volume_in(&mesh.vertices, mesh.tets[t]) <= flat)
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
                        && tet_volume_in(&mesh.vertices, mesh.tets[t]) <= flat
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

/// The faces of a positive tetrahedron `[a, b, c, d]`, wound outwards.
fn outward_faces([a, b, c, d]: [usize; 4]) -> [[usize; 3]; 4] {
    [[a, c, b], [a, b, d], [a, d, c], [b, c, d]]
}

/// Renumbers the vertices that some tetrahedron uses, dropping the rest.
fn drop_unreferenced(mesh: TetMesh) -> TetMesh {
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

/// The four faces of a tetrahedron with their vertices sorted (identity of a
/// face regardless of winding).
fn sorted_faces([a, b, c, d]: [usize; 4]) -> [[usize; 3]; 4] {
    [[a, b, c], [a, b, d], [a, c, d], [b, c, d]].map(|mut f| {
        f.sort_unstable();
        f
    })
}

/// Offset of cube corner `c` (bits x, y, z) in cell units.
fn corner_offset(c: usize) -> V3 {
    [(c & 1) as f64, ((c >> 1) & 1) as f64, ((c >> 2) & 1) as f64]
}

/// Faces used by exactly one tetrahedron, wound outwards. For a positive
/// tetrahedron `[a, b, c, d]` the outward faces are `acb`, `abd`, `adc`, `bcd`.
fn boundary_faces(tets: &[[usize; 4]]) -> Vec<[usize; 3]> {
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

/// Moves the boundary vertices onto the surface without letting any
/// tetrahedron fall below [`MIN_VOLUME_FRACTION`] of `rest_volume`. Each
/// sweep first moves every boundary vertex towards its closest surface point
/// ([`move_vertex`], then [`slide_to_surface`] if still short of it), then
/// relaxes every interior vertex: towards the mean of its neighbours where
/// that does not lower its smallest tetrahedron (a no-op on the untouched
/// lattice, whose stencil is symmetric), and away from its flattest
/// tetrahedron when that one is nearly flat ([`push_from_flattest`]), so
/// that the layer under a vertex that could not yet move makes room for it.
fn fit_boundary(mesh: &mut TetMesh, grid: &SurfaceGrid<'_>, rest_volume: f64) {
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
fn incident_tets(n_vertices: usize, tets: &[[usize; 4]]) -> Vec<Vec<usize>> {
    let mut incident = vec![Vec::new(); n_vertices];
    for (t, tet) in tets.iter().enumerate() {
        tet.iter().for_each(|&v| incident[v].push(t));
    }
    incident
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    /// The graded spleen mesh is a valid, conforming tetrahedralisation: all
    /// tetrahedra positive, boundary exactly the capsule grid (closed,
    /// manifold, outward, genus 0, 20 f² triangles on 10 f² + 2 nodes), the
    /// tetrahedra fill exactly the volume the capsule encloses, and the organ
    /// has the bundled size.
    #[test]
    fn graded_spleen_mesh_is_a_conforming_fill_of_the_capsule() {
        for f in [4, 10] {
            let m = spleen_tets(f, 110.0).unwrap();
            assert!(m.tets.iter().all(|&t| tet_volume_in(&m.vertices, t) > 0.0));
            let surface = TriMesh { vertices: m.vertices.clone(), triangles: m.boundary.clone() };
            let report = check_surface(&surface).unwrap();
            assert_eq!(report.triangles, 20 * f * f);
            assert_eq!(report.vertices, 10 * f * f + 2);
            assert_eq!((report.genus, report.components), (0, 1));
            let vol = volume_of(&m);
            assert!((vol - report.volume_mm3).abs() < 1e-9 * vol, "{vol} vs {}", report.volume_mm3);
            let extent = (0..3).map(|a| report.bbox_max[a] - report.bbox_min[a]).fold(0.0, f64::max);
            assert!((extent - 110.0).abs() < 1e-9);
            // Every face is shared by two tetrahedra or is on the capsule.
            let mut faces = HashMap::new();
            for &t in &m.tets {
                for f in outward_faces(t) {
                    let mut k = f;
                    k.sort_unstable();
                    *faces.entry(k).or_insert(0) += 1;
                }
            }
            assert!(faces.values().all(|&c| c <= 2));
        }
        assert!(matches!(spleen_tets(7, 110.0), Err(OrganError::InvalidFrequency { frequency: 7 })));
        assert!(matches!(spleen_tets(10, -1.0), Err(OrganError::InvalidExtent { .. })));
    }

    /// Axis-aligned box from `origin` with sides `size`, 12 outward triangles.
    fn box_mesh(origin: V3, size: V3) -> TriMesh {
        let vertices = (0..8).map(|c| add(origin, std::array::from_fn(|a| size[a] * corner_offset(c)[a]))).collect();
        let triangles = vec![
            [0, 2, 3],
            [0, 3, 1],
            [4, 5, 7],
            [4, 7, 6],
            [0, 1, 5],
            [0, 5, 4],
            [2, 6, 7],
            [2, 7, 3],
            [0, 4, 6],
            [0, 6, 2],
            [1, 3, 7],
            [1, 7, 5],
        ];
        TriMesh { vertices, triangles }
    }

    /// Torus of radii `big`, `small` on an `n × m` grid, wound outwards.
    fn torus(big: f64, small: f64, n: usize, m: usize) -> TriMesh {
        let tau = std::f64::consts::TAU;
        let mut vertices = Vec::new();
        for i in 0..n {
            for j in 0..m {
                let (th, ph) = (tau * i as f64 / n as f64, tau * j as f64 / m as f64);
                let r = big + small * ph.cos();
                vertices.push([r * th.cos(), r * th.sin(), small * ph.sin()]);
            }
        }
        let id = |i: usize, j: usize| (i % n) * m + j % m;
        let mut triangles = Vec::new();
        for i in 0..n {
            for j in 0..m {
                triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        TriMesh { vertices, triangles }
    }

    fn extents(mesh: &TriMesh) -> V3 {
        let (lo, hi) = bounding_box(mesh.vertices.iter().copied()).unwrap();
        sub(hi, lo)
    }

    /// z of the lowest crossing of the vertical line through `(x, y)`.
    fn lowest_hit(mesh: &TriMesh, x: f64, y: f64) -> Option<f64> {
        let mut lowest: Option<f64> = None;
        for t in &mesh.triangles {
            let [a, b, c] = t.map(|i| mesh.vertices[i]);
            let d = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            if d == 0.0 {
                continue;
            }
            let u = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / d;
            let v = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / d;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
                let z = a[2] + u * (b[2] - a[2]) + v * (c[2] - a[2]);
                lowest = Some(lowest.map_or(z, |l: f64| l.min(z)));
            }
        }
        lowest
    }

    #[test]
    fn kuhn_tetrahedra_are_positive_and_fill_the_cube() {
        let volumes = KUHN.map(|t| {
            let [a, b, c, d] = t.map(corner_offset);
            tet_volume(a, b, c, d)
        });
        assert!(volumes.iter().all(|&v| (v - 1.0 / 6.0).abs() < 1e-15), "{volumes:?}");
        let mut paths: Vec<[usize; 4]> = KUHN
            .map(|mut t| {
                t.sort_unstable();
                t
            })
            .to_vec();
        paths.sort_unstable();
        paths.dedup();
        assert_eq!(paths.len(), 6);
    }

    #[test]
    fn box_passes_with_exact_volume_and_area() {
        let m = box_mesh([1.0, -2.0, 0.5], [2.0, 3.0, 4.0]);
        let r = check_surface(&m).unwrap();
        assert_eq!((r.vertices, r.triangles, r.edges, r.components, r.genus), (8, 12, 18, 1, 0));
        assert!((r.volume_mm3 - 24.0).abs() < 1e-12, "volume {}", r.volume_mm3);
        assert!((r.area_mm2 - 52.0).abs() < 1e-12, "area {}", r.area_mm2);
        assert_eq!((r.bbox_min, r.bbox_max), ([1.0, -2.0, 0.5], [3.0, 1.0, 4.5]));
    }

    #[test]
    fn torus_has_genus_one() {
        let r = check_surface(&torus(30.0, 10.0, 48, 24)).unwrap();
        assert_eq!((r.genus, r.components), (1, 1));
        let exact = 2.0 * std::f64::consts::PI.powi(2) * 30.0 * 100.0;
        assert!((r.volume_mm3 - exact).abs() < 0.02 * exact);
    }

    #[test]
    fn open_mesh_is_not_closed() {
        let mut m = box_mesh([0.0; 3], [1.0; 3]);
        m.triangles.remove(5);
        match check_surface(&m) {
            Err(OrganError::NotClosed { boundary_edges: 3, .. }) => {}
            other => panic!("expected NotClosed with 3 boundary edges, got {other:?}"),
        }
    }

    #[test]
    fn one_flipped_face_is_inconsistent() {
        let mut m = box_mesh([0.0; 3], [1.0; 3]);
        m.triangles[7].swap(0, 1);
        match check_surface(&m) {
            Err(OrganError::InconsistentOrientation { edges: 3, .. }) => {}
            other => panic!("expected InconsistentOrientation on 3 edges, got {other:?}"),
        }
    }

    #[test]
    fn inside_out_and_bad_meshes_are_named() {
        let mut m = box_mesh([0.0; 3], [1.0; 3]);
        reverse_orientation(&mut m);
        assert!(matches!(check_surface(&m), Err(OrganError::InsideOut { volume }) if (volume + 1.0).abs() < 1e-12));
        reverse_orientation(&mut m);
        assert!(check_surface(&m).is_ok());

        let mut d = m.clone();
        d.vertices[7] = d.vertices[6];
        assert!(matches!(check_surface(&d), Err(OrganError::Degenerate { count: 2, .. })), "{:?}", check_surface(&d));

        let mut i = m.clone();
        i.triangles[0][1] = 99;
        assert!(matches!(check_surface(&i), Err(OrganError::IndexOutOfRange { index: 99, .. })));

        let mut n = m.clone();
        n.vertices[3][2] = f64::NAN;
        assert!(matches!(check_surface(&n), Err(OrganError::NonFinite { vertex: 3, .. })));

        assert!(matches!(
            check_surface(&TriMesh { vertices: vec![], triangles: vec![] }),
            Err(OrganError::Empty { .. })
        ));

        // A duplicated face makes three triangles share its edges.
        let mut dup = m.clone();
        dup.triangles.push(m.triangles[0]);
        assert!(matches!(check_surface(&dup), Err(OrganError::NonManifold { faces: 3, .. })));

        // Two boxes sharing one corner: edge-manifold, not vertex-manifold.
        let mut two = box_mesh([0.0; 3], [1.0; 3]);
        let other = box_mesh([1.0; 3], [1.0; 3]);
        let base = two.vertices.len();
        two.vertices.extend(&other.vertices);
        two.triangles.extend(other.triangles.iter().map(|t| t.map(|v| if v == 0 { 7 } else { base + v })));
        assert!(matches!(check_surface(&two), Err(OrganError::NonManifoldVertex { vertex: 7, fans: 2 })));
    }

    #[test]
    fn normalise_centres_and_scales() {
        let mut m = box_mesh([10.0, 20.0, 30.0], [2.0, 4.0, 1.0]);
        normalise(&mut m, Some(110.0));
        let (lo, hi) = bounding_box(m.vertices.iter().copied()).unwrap();
        assert_eq!((lo, hi), ([-27.5, -55.0, -13.75], [27.5, 55.0, 13.75]));
        normalise(&mut m, Some(f64::NAN));
        assert_eq!(extents(&m), [55.0, 110.0, 27.5]);
    }

    #[test]
    fn files_load_welded_in_every_format() {
        let dir = tempfile::tempdir().unwrap();
        let m = box_mesh([0.0; 3], [1.0, 2.0, 3.0]);

        // OBJ with two groups that share their seam vertices by index, plus a quad.
        let mut obj = String::new();
        for v in &m.vertices {
            obj += &format!("v {} {} {}\n", v[0], v[1], v[2]);
        }
        obj += "g first\n";
        for t in &m.triangles[..6] {
            obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        obj += "g second\nf 3 7 8 4\n"; // the +y quad (2, 6, 7, 3 zero-based)
        for t in &m.triangles[8..] {
            obj += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        let obj_path = dir.path().join("box.OBJ");
        std::fs::write(&obj_path, obj).unwrap();
        let r = check_surface(&load_surface(&obj_path).unwrap()).unwrap();
        assert_eq!((r.vertices, r.triangles), (8, 12));
        assert!((r.volume_mm3 - 6.0).abs() < 1e-12);

        let stl_path = dir.path().join("box.stl");
        let facets: Vec<stl_io::Triangle> = m
            .triangles
            .iter()
            .map(|t| stl_io::Triangle {
                normal: stl_io::Normal::new([0.0; 3]),
                vertices: t.map(|v| stl_io::Vertex::new(m.vertices[v].map(|c| c as f32))),
            })
            .collect();
        stl_io::write_stl(&mut std::fs::File::create(&stl_path).unwrap(), facets.iter()).unwrap();
        let s = load_surface(&stl_path).unwrap();
        let r = check_surface(&s).unwrap();
        assert_eq!((r.vertices, r.triangles), (8, 12));

        let bad = dir.path().join("box.ply");
        std::fs::write(&bad, "ply").unwrap();
        assert!(matches!(load_surface(&bad), Err(OrganError::UnsupportedFormat { .. })));
        assert!(matches!(load_surface(&dir.path().join("missing.obj")), Err(OrganError::Io { .. })));
        let garbage = dir.path().join("garbage.glb");
        std::fs::write(&garbage, b"glTF not really").unwrap();
        let e = load_surface(&garbage).unwrap_err();
        assert!(matches!(e, OrganError::Parse { .. }) && e.to_string().contains("garbage.glb"), "{e}");
    }

    #[test]
    fn gltf_with_data_uri_and_mirroring_node_loads() {
        // One triangle-list primitive (the box) under a node that mirrors x
        // and translates: the loader must keep the surface outward.
        let m = box_mesh([0.0; 3], [1.0, 2.0, 3.0]);
        let mut bytes: Vec<u8> = Vec::new();
        m.vertices.iter().flatten().for_each(|&c| bytes.extend((c as f32).to_le_bytes()));
        let index_offset = bytes.len();
        m.triangles.iter().flatten().for_each(|&i| bytes.extend((i as u16).to_le_bytes()));
        const B64: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut b64 = String::new();
        for chunk in bytes.chunks(3) {
            let n = chunk.iter().enumerate().fold(0u32, |acc, (k, &b)| acc | (b as u32) << (16 - 8 * k));
            for k in 0..4 {
                b64.push(if k <= chunk.len() { B64[(n >> (18 - 6 * k)) as usize & 63] as char } else { '=' });
            }
        }
        assert_eq!(decode_base64(&b64).unwrap(), bytes);
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],
            "nodes":[{{"children":[1],"scale":[-1,1,1]}},{{"mesh":0,"translation":[5,0,0]}}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
            "buffers":[{{"byteLength":{len},"uri":"data:application/octet-stream;base64,{b64}"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{index_offset}}},
                           {{"buffer":0,"byteOffset":{index_offset},"byteLength":{ilen}}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":8,"type":"VEC3","min":[0,0,0],"max":[1,2,3]}},
                         {{"bufferView":1,"componentType":5123,"count":36,"type":"SCALAR"}}]}}"#,
            len = bytes.len(),
            ilen = bytes.len() - index_offset,
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("box.gltf");
        std::fs::write(&path, json).unwrap();
        let s = load_surface(&path).unwrap();
        let r = check_surface(&s).unwrap();
        assert!((r.volume_mm3 - 6.0).abs() < 1e-12);
        assert_eq!((r.bbox_min, r.bbox_max), ([-6.0, 0.0, 0.0], [-5.0, 2.0, 3.0]));
    }

    #[test]
    fn spleen_is_a_valid_closed_surface() {
        for level in [2, 4] {
            let m = generate_spleen(level);
            let r = check_surface(&m).unwrap();
            eprintln!("spleen level {level}: {r:?}");
            assert_eq!((r.genus, r.components, r.triangles), (0, 1, 20 << (2 * level)));
        }
    }

    #[test]
    fn spleen_has_the_size_of_a_spleen() {
        let mut m = generate_spleen(4);
        let raw = extents(&m);
        normalise(&mut m, Some(110.0));
        let e = extents(&m);
        eprintln!("spleen extents raw {raw:?} mm, normalised {e:?} mm");
        for (got, want) in e.iter().zip([110.0, 70.0, 40.0]) {
            assert!((got - want).abs() <= 0.15 * want, "extent {got} vs {want}");
        }
        let v = check_surface(&m).unwrap().volume_mm3;
        assert!((100e3..200e3).contains(&v), "volume {v} mm³");
    }

    /// The hilum: somewhere along the mid-length section, the lower
    /// (visceral) face lies well above the chord between the lower face
    /// 15 mm to either side. Such a point is inside the convex hull (above a
    /// chord of the surface, below the upper face), so the face is concave.
    #[test]
    fn spleen_has_a_concave_hilum_on_its_visceral_face() {
        let m = generate_spleen(4);
        let (lo, hi) = bounding_box(m.vertices.iter().copied()).unwrap();
        let mut deepest = (f64::NEG_INFINITY, 0.0);
        let mut y = lo[1] + 16.0;
        while y < hi[1] - 16.0 {
            if let (Some(z0), Some(zl), Some(zr)) =
                (lowest_hit(&m, 0.0, y), lowest_hit(&m, 0.0, y - 15.0), lowest_hit(&m, 0.0, y + 15.0))
            {
                let depth = z0 - 0.5 * (zl + zr);
                if depth > deepest.0 {
                    deepest = (depth, y);
                }
            }
            y += 1.0;
        }
        eprintln!("hilum groove: {:.2} mm above the chord at y = {:.1} mm", deepest.0, deepest.1);
        assert!(deepest.0 > 3.0, "no concave groove on the visceral face: {deepest:?}");
        // And the face is concave along the length too (the crescent).
        let (zc, ze) = (lowest_hit(&m, 0.0, deepest.1).unwrap(), lowest_hit(&m, 35.0, deepest.1).unwrap());
        let zw = lowest_hit(&m, -35.0, deepest.1).unwrap();
        assert!(zc > 0.5 * (ze + zw) + 3.0, "visceral face not concave lengthwise: {zc} vs {ze}, {zw}");
    }

    #[test]
    fn winding_number_separates_inside_from_outside_even_on_edges() {
        let m = box_mesh([0.0; 3], [2.0; 3]);
        let caster = RayCaster::new(&m);
        // Rays through face diagonals, edges and vertices of the box.
        for (p, inside) in [
            ([1.0, 1.0, 1.0], true),
            ([0.5, 0.5, 0.5], true),
            ([1.5, 2.0, 2.0], false),
            ([-1.0, 0.0, 0.0], false),
            ([-1.0, 1.0, 1.0], false),
            ([1.0, 0.0, 1.0], true),
            ([3.0, 1.0, 1.0], false),
        ] {
            let w = caster.winding(p);
            assert!(w == 0 || w == 1, "winding {w} at {p:?}");
            if p != [1.0, 0.0, 1.0] {
                assert_eq!(w == 1, inside, "at {p:?}");
            }
        }
    }

    #[test]
    fn closest_point_matches_brute_force() {
        let m = generate_spleen(3);
        let grid = SurfaceGrid::new(&m);
        for k in 0..200 {
            let f = k as f64;
            let p = [70.0 * (0.37 * f).sin(), 45.0 * (0.91 * f).cos(), 30.0 * (1.7 * f).sin()];
            let (_, d) = grid.closest(p);
            let brute = m
                .triangles
                .iter()
                .map(|t| norm(sub(p, closest_on_triangle(p, t.map(|v| m.vertices[v])))))
                .fold(f64::INFINITY, f64::min);
            assert!((d - brute).abs() < 1e-9, "{d} vs {brute} at {p:?}");
        }
    }

    /// Tetrahedralises and checks the result against the surface; returns
    /// the relative volume error.
    fn check_tets(name: &str, surface: &TriMesh, spacing: f64) -> (TetMesh, f64) {
        let start = Instant::now();
        let t = tetrahedralize(surface, spacing).unwrap();
        let elapsed = start.elapsed();
        let rest = spacing.powi(3) / 6.0;
        let min = t.tets.iter().map(|&k| tet_volume_in(&t.vertices, k)).fold(f64::INFINITY, f64::min);
        assert!(min >= MIN_VOLUME_FRACTION * rest * (1.0 - 1e-9), "{name}: tet volume {min} of {rest}");
        let mut used = vec![false; t.vertices.len()];
        t.tets.iter().flatten().for_each(|&v| used[v] = true);
        assert!(used.iter().all(|&u| u), "{name}: unreferenced vertices");

        // The boundary is closed and outward: its divergence-theorem volume
        // equals the tetrahedra's.
        let shell = TriMesh { vertices: t.vertices.clone(), triangles: t.boundary.clone() };
        let (shell_volume, _) = volume_and_area(&shell, [0.0; 3]);
        let volume = volume_of(&t);
        assert!((shell_volume - volume).abs() < 1e-9 * volume, "{name}: boundary {shell_volume} vs {volume}");
        // And it is a closed manifold surface of the same topology as the input.
        let (rs, ri) = (check_surface(&shell).unwrap(), check_surface(surface).unwrap());
        assert_eq!((rs.genus, rs.components), (ri.genus, ri.components), "{name}: boundary topology");

        let grid = SurfaceGrid::new(surface);
        let worst = t.boundary.iter().flatten().map(|&v| grid.closest(t.vertices[v]).1).fold(0.0, f64::max);
        assert!(worst <= 0.5 * spacing, "{name}: boundary vertex {worst} mm from the surface");

        let target = check_surface(surface).unwrap().volume_mm3;
        let error = (volume - target) / target;
        eprintln!(
            "{name} @ {spacing} mm: {} tets, {} vertices, {} boundary faces, volume {:.0} vs {:.0} mm³ ({:+.2} %), \
             worst boundary distance {:.3} mm, min tet volume {:.2} of lattice, {:.0} ms",
            t.tets.len(),
            t.vertices.len(),
            t.boundary.len(),
            volume,
            target,
            100.0 * error,
            worst,
            min / rest,
            elapsed.as_secs_f64() * 1e3
        );
        (t, error.abs())
    }

    #[test]
    fn spleen_tetrahedralises_and_converges() {
        let m = generate_spleen(4);
        let (_, e8) = check_tets("spleen", &m, 8.0);
        let (_, e5) = check_tets("spleen", &m, 5.0);
        assert!(e5 < 0.05, "volume error {e5} at 5 mm");
        assert!(e5 < e8, "no convergence: {e5} at 5 mm vs {e8} at 8 mm");
    }

    #[test]
    fn tetrahedralize_refuses_bad_input() {
        let m = box_mesh([0.0; 3], [10.0; 3]);
        assert!(matches!(tetrahedralize(&m, 0.0), Err(OrganError::InvalidSpacing { .. })));
        assert!(matches!(tetrahedralize(&m, f64::NAN), Err(OrganError::InvalidSpacing { .. })));
        assert!(matches!(tetrahedralize(&m, 1e-4), Err(OrganError::LatticeTooLarge { .. })));
        assert!(matches!(tetrahedralize(&m, 100.0), Err(OrganError::NoTetsInside { .. })));
        let mut open = m.clone();
        open.triangles.pop();
        assert!(matches!(tetrahedralize(&open, 2.0), Err(OrganError::NotClosed { .. })));
        let (t, error) = check_tets("box", &m, 2.5);
        assert!(error < 1e-9, "box volume error {error}");
        assert_eq!(t.tets.len(), 6 * 4 * 4 * 4);
    }

    fn reference_spleen(file: &str) -> Option<TriMesh> {
        let path = Path::new("../shared/assets/spleen").join(file);
        if !path.exists() {
            eprintln!("skipping: {} is missing", path.display());
            return None;
        }
        Some(load_surface(&path).unwrap())
    }

    #[test]
    fn reference_spleens_load_check_and_tetrahedralise() {
        for file in ["female-closed.obj", "male-closed.obj"] {
            let Some(mut m) = reference_spleen(file) else { continue };
            let r = check_surface(&m).unwrap();
            eprintln!("{file}: {r:?}");
            assert_eq!((r.genus, r.components), (0, 1));
            normalise(&mut m, Some(110.0));
            let (mut t, mut error) = check_tets(file, &m, 8.0);
            if t.tets.len() < 2000 {
                (t, error) = check_tets(file, &m, 6.0);
            }
            assert!(t.tets.len() >= 2000, "{file}: only {} tets", t.tets.len());
            assert!(error < 0.08, "{file}: volume error {error}");
        }
    }

    #[test]
    fn reference_patches_glb_welds_into_the_closed_surface() {
        for (glb, obj) in [("female-patches.glb", "female-closed.obj"), ("male-patches.glb", "male-closed.obj")] {
            let (Some(patches), Some(closed)) = (reference_spleen(glb), reference_spleen(obj)) else { continue };
            let (rp, rc) = (check_surface(&patches).unwrap(), check_surface(&closed).unwrap());
            eprintln!("{glb}: {rp:?}");
            assert_eq!((rp.vertices, rp.triangles, rp.genus), (rc.vertices, rc.triangles, 0));
            assert!((rp.volume_mm3 - rc.volume_mm3).abs() < 1e-6 * rc.volume_mm3);
        }
    }
}
