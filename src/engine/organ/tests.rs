use super::check::{bounding_box, check_topology, volume_and_area};
use super::fit::MIN_VOLUME_FRACTION;
use super::inside::{closest_on_triangle, RayCaster, SurfaceGrid};
use super::lattice::{corner_offset, KUHN};
use super::load::decode_base64;
use super::tet_mesh::outward_faces;
use super::*;
use crate::engine::mesh::TriMesh;
use crate::math::{add, norm, sub, tet_volume, tet_volume_of, V3};
use std::collections::HashMap;
use std::path::Path;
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
        assert!(m.tets.iter().all(|&t| tet_volume_of(&m.vertices, t) > 0.0));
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

    assert!(matches!(check_surface(&TriMesh { vertices: vec![], triangles: vec![] }), Err(OrganError::Empty { .. })));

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
/// Crossing boundary-triangle pairs the lattice mesher is known to leave on
/// a reference spleen (see [`check_tets`]).
const KNOWN_LATTICE_CROSSINGS: usize = 5;

fn check_tets(name: &str, surface: &TriMesh, spacing: f64) -> (TetMesh, f64) {
    let start = Instant::now();
    let t = tetrahedralize(surface, spacing).unwrap();
    let elapsed = start.elapsed();
    let rest = spacing.powi(3) / 6.0;
    let min = t.tets.iter().map(|&k| tet_volume_of(&t.vertices, k)).fold(f64::INFINITY, f64::min);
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
    let (rs, ri) = (check_topology(&shell).unwrap(), check_surface(surface).unwrap());
    assert_eq!((rs.genus, rs.components), (ri.genus, ri.components), "{name}: boundary topology");
    // Crossing boundary triangles (the self-intersection check came after
    // this mesher): a known, open defect of the fitted lattice boundary on
    // the reference spleens (measured: female 1 pair, male 0 and 5 at the
    // two spacings; issue 17).
    // Counted, bounded, printed: more than this is a regression.
    let crossing = super::intersect::self_intersections(&shell, 100);
    eprintln!("{name}: {} crossing boundary triangle pairs", crossing.len());
    assert!(crossing.len() <= KNOWN_LATTICE_CROSSINGS, "{name}: {} crossing boundary pairs", crossing.len());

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

/// A reference spleen from `../shared/assets/spleen`, or `None` (the test
/// skips) when it is missing, unless `KEYHOLE_REQUIRE_ASSETS=1` or `CI=true`
/// (`.ci/run` sets the first and checks the files) makes that a failure.
fn reference_spleen(file: &str) -> Option<TriMesh> {
    let path = Path::new("../shared/assets/spleen").join(file);
    if !path.exists() {
        let var = |k: &str, v: &str| std::env::var(k).is_ok_and(|x| x == v);
        let required = var("KEYHOLE_REQUIRE_ASSETS", "1") || var("CI", "true");
        assert!(!required, "KEYHOLE_REQUIRE_ASSETS=1 or CI=true but {} is missing", path.display());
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

/// The boundary of `t` as a surface on its own vertices only.
fn capsule_of(t: &TetMesh) -> TriMesh {
    let mut index: HashMap<usize, usize> = HashMap::new();
    let mut vertices = vec![];
    let triangles = t
        .boundary
        .iter()
        .map(|f| {
            f.map(|n| {
                *index.entry(n).or_insert_with(|| {
                    vertices.push(t.vertices[n]);
                    vertices.len() - 1
                })
            })
        })
        .collect();
    TriMesh { vertices, triangles }
}

/// The graded capsule of a thin organ crosses nowhere (issue 17): the
/// bundled spleen flattened (0.5 and 0.35 of its thickness) and widened
/// (1.2 and 1.4 times), so that its rim is thinner than the lattice
/// spacing. The unguarded projection onto the surface crossed 12, 22 and
/// 22 pairs of capsule triangles there (measured; the lattice boundary and
/// its 1-to-4 division none), as on the male HuBMAP spleen's thin pole;
/// the guarded one leaves none, every tetrahedron positive.
#[test]
fn a_thin_organ_gets_a_graded_capsule_without_crossings() {
    for (thickness, width) in [(0.5, 1.2), (0.35, 1.2), (0.35, 1.4)] {
        let mut surface = generate_spleen(4);
        normalise(&mut surface, Some(110.0));
        surface.vertices.iter_mut().for_each(|p| {
            p[1] *= width;
            p[2] *= thickness;
        });
        let name = format!("thickness ×{thickness}, width ×{width}");
        let t = graded_tets(&surface, BENCHMARK_CAPSULE_NODES).unwrap();
        assert!(t.tets.iter().all(|&k| tet_volume_of(&t.vertices, k) > 0.0), "{name}: a flat tetrahedron");
        let capsule = capsule_of(&t);
        let report = check_surface(&capsule).unwrap_or_else(|e| panic!("{name}: {e}"));
        eprintln!("{name}: {} capsule nodes, {} tets", capsule.vertices.len(), t.tets.len());
        assert_eq!(report.genus, 0, "{name}");
    }
}
