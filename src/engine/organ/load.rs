//! Loading: OBJ, STL and glTF/GLB readers, the weld of bit-identical
//! vertices, and orientation reversal.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use crate::engine::mesh::TriMesh;
use crate::math::{cross, dot, V3};

use super::check::{check_surface, SurfaceReport};
use super::OrganError;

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
    /// Names of the parts seen (whether or not a part filter kept them).
    parts: Vec<String>,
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
    load_surface_part(path, None)
}

/// [`load_surface`] of one named part only: an OBJ object or group, or a
/// glTF node or mesh called `part` (`None`: all of them).
pub fn load_surface_part(path: &Path, part: Option<&str>) -> Result<TriMesh, OrganError> {
    let format = format_of(path)?;
    if let (Some(part), Format::Stl) = (part, format) {
        return Err(OrganError::NoSuchPart { path: path.to_path_buf(), part: part.to_string(), parts: vec![] });
    }
    let bytes = std::fs::read(path).map_err(|source| OrganError::Io { path: path.to_path_buf(), source })?;
    let parse = |message: String| OrganError::Parse { path: path.to_path_buf(), message };
    let soup = match format {
        Format::Obj => read_obj(&bytes, part).map_err(parse)?,
        Format::Stl => read_stl(&bytes).map_err(parse)?,
        Format::Gltf => read_gltf(&bytes, path.parent().unwrap_or(Path::new("")), part).map_err(parse)?,
    };
    if let Some(part) = part.filter(|&q| soup.parts.iter().all(|p| p != q)) {
        let mut parts = soup.parts.clone();
        parts.sort();
        parts.dedup();
        return Err(OrganError::NoSuchPart { path: path.to_path_buf(), part: part.to_string(), parts });
    }
    if soup.triangles.is_empty() {
        return Err(OrganError::NoTriangles { path: path.to_path_buf() });
    }
    Ok(weld(soup))
}

/// The named parts of a mesh file (OBJ objects and groups, glTF nodes and
/// meshes with a name), in file order, without duplicates; empty for STL.
pub fn surface_parts(path: &Path) -> Result<Vec<String>, OrganError> {
    let format = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|source| OrganError::Io { path: path.to_path_buf(), source })?;
    let parse = |message: String| OrganError::Parse { path: path.to_path_buf(), message };
    let soup = match format {
        Format::Obj => read_obj(&bytes, None).map_err(parse)?,
        Format::Stl => return Ok(vec![]),
        Format::Gltf => read_gltf(&bytes, path.parent().unwrap_or(Path::new("")), None).map_err(parse)?,
    };
    let mut parts: Vec<String> = vec![];
    for p in soup.parts {
        if !p.is_empty() && !parts.contains(&p) {
            parts.push(p);
        }
    }
    Ok(parts)
}

/// An organ's closed surface from a file: `part` if named; otherwise the
/// whole file if it passes [`check_surface`], else its only part that does
/// (a GLB of labelled patches plus one closed organ); with several closed
/// parts or none, the whole file's check error, or
/// [`OrganError::ChoosePart`] listing the parts.
pub fn load_organ_surface(path: &Path, part: Option<&str>) -> Result<(TriMesh, SurfaceReport), OrganError> {
    let in_file = |e: OrganError| OrganError::InFile { path: path.to_path_buf(), source: Box::new(e) };
    if part.is_some() {
        let mesh = load_surface_part(path, part)?;
        return check_surface(&mesh).map(|r| (mesh, r)).map_err(in_file);
    }
    let mesh = load_surface(path)?;
    let whole = match check_surface(&mesh) {
        Ok(report) => return Ok((mesh, report)),
        Err(e) => e,
    };
    let parts = surface_parts(path)?;
    if parts.len() < 2 {
        return Err(in_file(whole));
    }
    let closed: Vec<(TriMesh, SurfaceReport)> = parts
        .iter()
        .filter_map(|p| load_surface_part(path, Some(p)).ok())
        .filter_map(|m| check_surface(&m).ok().map(|r| (m, r)))
        .collect();
    match <[_; 1]>::try_from(closed) {
        Ok([one]) => Ok(one),
        Err(_) => Err(OrganError::ChoosePart { path: path.to_path_buf(), whole: Box::new(whole), parts }),
    }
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

fn read_obj(bytes: &[u8], part: Option<&str>) -> Result<Soup, String> {
    let options =
        tobj::LoadOptions { triangulate: true, ignore_points: true, ignore_lines: true, ..Default::default() };
    // Materials are irrelevant to mechanics: a missing .mtl is not an error.
    let (models, _materials) =
        tobj::load_obj_buf(&mut Cursor::new(bytes), &options, |_: &Path| Err(tobj::LoadError::OpenFileFailed))
            .map_err(|e| e.to_string())?;
    let mut soup = Soup::default();
    for model in &models {
        soup.parts.push(model.name.clone());
        if part.is_some_and(|p| p != model.name) {
            continue;
        }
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
    let mut soup = Soup {
        vertices: mesh.vertices.iter().map(|v| v.0.map(f64::from)).collect(),
        triangles: Vec::new(),
        parts: Vec::new(),
    };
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

fn read_gltf(bytes: &[u8], dir: &Path, part: Option<&str>) -> Result<Soup, String> {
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
    let mut instances: Vec<(gltf::Mesh<'_>, M4, Option<&str>)> = Vec::new();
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
                    instances.push((mesh, world, node.name()));
                }
                stack.extend(node.children().map(|c| (c, world, depth + 1)));
            }
        }
        None => instances.extend(gltf.meshes().map(|m| (m, IDENTITY, None))),
    }

    let mut soup = Soup::default();
    for (mesh, world, node_name) in &instances {
        let names: Vec<&str> = node_name.iter().copied().chain(mesh.name()).collect();
        soup.parts.extend(names.iter().map(|n| n.to_string()));
        if part.is_some_and(|p| !names.contains(&p)) {
            continue;
        }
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
pub(super) fn decode_base64(text: &str) -> Option<Vec<u8>> {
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
