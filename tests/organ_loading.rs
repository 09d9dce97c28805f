//! A patient's organ: the HuBMAP reference spleens (male and female, from
//! `../shared/assets/spleen/`, never copied) loaded, brought to
//! millimetres, meshed surface-graded at the benchmark's capsule
//! resolution and stepped at dt = 2 ms with a probe in contact; and every
//! class of bad surface refused with a message naming the defect and where.

use std::path::{Path, PathBuf};

use glam::DVec3;
use keyhole::engine::mesh::TriMesh;
use keyhole::engine::organ::{check_surface, volume_of, MAX_SURFACE_TRIANGLES};
use keyhole::sim::instrument::{Instrument, TipShape, TrocarPose};
use keyhole::sim::organ_source::{MeshKind, OrganSource, Units};
use keyhole::sim::runtime::SceneConfig;
use keyhole::sim::spleen::{Attachment, ContactSampling, SceneSetup, Simulation};

fn spleen(file: &str) -> PathBuf {
    Path::new("../shared/assets/spleen").join(file)
}

fn source(path: PathBuf) -> OrganSource {
    OrganSource { file: Some(path), ..OrganSource::default() }
}

#[test]
fn both_reference_spleens_mesh_graded_and_step_with_a_probe_in_contact() {
    // Longest extents along the principal axes (the README's boxes are in
    // the atlas frame: 110 × 119 × 89 and 90 × 102 × 71 mm).
    for (file, length) in [("male-closed.obj", 138.5), ("female-closed.obj", 115.0)] {
        let started = std::time::Instant::now();
        let organ = source(spleen(file)).build(4, 8.0, Attachment::default()).unwrap();
        let (capsule, tets) = (organ.surface_nodes.len(), organ.tets.tets.len());
        eprintln!(
            "{file}: {capsule} capsule nodes, {} nodes, {tets} tets, {} attached, meshed in {:.1} s",
            organ.tets.vertices.len(),
            organ.attached.len(),
            started.elapsed().as_secs_f64()
        );
        // The benchmark's capsule resolution (1,002 nodes), within a fifth.
        assert!((800..=1250).contains(&capsule), "{file}: {capsule} capsule nodes");
        // Metres detected: the longest extent as the atlas gives it.
        let x = &organ.tets.vertices;
        let extent = (0..3)
            .map(|a| x.iter().map(|p| p[a]).fold(f64::MIN, f64::max) - x.iter().map(|p| p[a]).fold(f64::MAX, f64::min))
            .fold(0.0, f64::max);
        eprintln!("{file}: {extent:.1} mm long");
        assert!((extent - length).abs() < 8.0, "{file}: {extent} mm long");
        // A solid: every tetrahedron positive, the capsule closed and manifold,
        // the volume the surface's (the README gives 230 and 191 mL).
        assert!(organ.tets.tets.iter().all(|&t| keyhole::math::tet_volume_of(x, t) > 0.0));
        // Closed, manifold, oriented and free of crossing triangle pairs (the
        // projection onto the surface once folded 14 pairs over the male
        // spleen's thin pole and a notch of its border).
        match check_surface(&organ.capsule_mesh()) {
            Ok(report) => assert_eq!(report.genus, 0),
            Err(e) => panic!("{file}: the graded capsule is not a closed oriented manifold free of crossings: {e}"),
        }
        let (_, surface_report) = keyhole::engine::organ::load_organ_surface(&spleen(file), None).unwrap();
        let want = surface_report.volume_mm3 * 1e9;
        let got = volume_of(&organ.tets);
        assert!((got / want - 1.0).abs() < 0.06, "{file}: volume {got} mm³ against the surface's {want}");
        assert!(organ.attached.len() >= 3, "{file}: {} attached nodes", organ.attached.len());

        // Stepped at dt = 2 ms with the runtime's settings and a probe 3 mm in.
        let organ = organ.with_contact_sampling(ContactSampling::Edges);
        let config = SceneConfig::default();
        let law = config.preset.law().unwrap();
        let top = DVec3::from_array(organ.tets.vertices[organ.top_node_near(0.0, 0.0, 15.0).unwrap()]);
        let probe =
            |d: f64| Instrument { shape: TipShape::BallProbe { radius: 10.0 }, pose: TrocarPose::above(top, d) };
        let mut sim = Simulation::new(
            organ,
            &law,
            config.preset.interior().unwrap(),
            SceneSetup::elastic(Attachment::default(), vec![probe(-1.0)], false),
        )
        .unwrap();
        assert_eq!(sim.dt, 0.002);
        sim.damping = config.damping;
        sim.newton = config.newton;
        let mut force = 0.0;
        let stepping = std::time::Instant::now();
        for s in 1..=60 {
            sim.set_instrument_pose(0, probe((-1.0 + 4.0 * s as f64 / 40.0).min(3.0)).pose);
            let r = sim.step().unwrap();
            force = r.reactions[0].force.z;
            assert!(sim.x.iter().flatten().all(|c| c.is_finite()));
        }
        eprintln!("{file}: probe 3 mm in, force {force:.3} N, 60 steps in {:.1} s", stepping.elapsed().as_secs_f64());
        assert!(force > 1e-3, "{file}: the probe feels {force} N");
    }
}

#[test]
fn units_and_length_scale_the_loaded_organ() {
    let extent = |s: OrganSource| {
        let (m, _) = s.load_aligned(s.file.as_deref().unwrap()).unwrap();
        (0..3)
            .map(|a| {
                m.vertices.iter().map(|p| p[a]).fold(f64::MIN, f64::max)
                    - m.vertices.iter().map(|p| p[a]).fold(f64::MAX, f64::min)
            })
            .fold(0.0, f64::max)
    };
    let female = spleen("female-closed.obj");
    let auto = extent(source(female.clone()));
    eprintln!("female, units auto: {auto:.2} mm");
    assert!((100.0..130.0).contains(&auto), "{auto}");
    assert_eq!(extent(OrganSource { units: Units::M, ..source(female.clone()) }), auto);
    assert!(
        (extent(OrganSource { units: Units::Cm, length_mm: Some(80.0), ..source(female.clone()) }) - 80.0).abs() < 1e-6
    );
    assert!((extent(OrganSource { length_mm: Some(110.0), ..source(female.clone()) }) - 110.0).abs() < 1e-6);
    // Principal axes: longest along x, shortest along z.
    let (m, _) = source(female.clone()).load_aligned(&female).unwrap();
    let span = |a: usize| {
        m.vertices.iter().map(|p| p[a]).fold(f64::MIN, f64::max)
            - m.vertices.iter().map(|p| p[a]).fold(f64::MAX, f64::min)
    };
    assert!(span(0) >= span(1) && span(1) >= span(2), "{} {} {}", span(0), span(1), span(2));
    // Read as millimetres, the metre file is a 0.1 mm organ: refused.
    let e = OrganSource { units: Units::Mm, ..source(female.clone()) }.build(4, 8.0, Attachment::default());
    let msg = e.err().expect("a 0.1 mm organ is refused").to_string();
    assert!(msg.contains("mm long") && msg.contains("--units"), "{msg}");
    let e = OrganSource { length_mm: Some(-3.0), ..source(female) }.build(4, 8.0, Attachment::default());
    assert!(e.err().unwrap().to_string().contains("--length-mm -3"));
}

/// A GLB of labelled patches: the whole file is the closed organ (the
/// patches share their seam vertices exactly); one patch is open, and is
/// refused as such; an unknown part is refused with the list of parts.
#[test]
fn a_multi_part_glb_loads_whole_or_by_part() {
    let glb = spleen("female-patches.glb");
    let organ = source(glb.clone()).build(4, 8.0, Attachment::default()).unwrap();
    assert!(organ.surface_nodes.len() > 800);
    let parts = keyhole::engine::organ::surface_parts(&glb).unwrap();
    eprintln!("parts: {parts:?}");
    assert!(parts.len() >= 5, "{parts:?}");
    let e = OrganSource { part: Some(parts[0].clone()), ..source(glb.clone()) }.build(4, 8.0, Attachment::default());
    let msg = e.err().expect("one open patch is refused").to_string();
    eprintln!("{msg}");
    assert!(msg.contains("not closed"), "{msg}");
    let e = OrganSource { part: Some("no such part".into()), ..source(glb) }.build(4, 8.0, Attachment::default());
    let msg = e.err().unwrap().to_string();
    eprintln!("{msg}");
    assert!(msg.contains("no part named \"no such part\"") && msg.contains(&parts[0]), "{msg}");
}

#[test]
fn the_lattice_mesh_is_there_for_comparison() {
    let organ = OrganSource { mesh: MeshKind::Lattice, ..source(spleen("female-closed.obj")) }
        .build(4, 8.0, Attachment::default())
        .unwrap();
    assert!(organ.surface_nodes.len() < 600, "{}", organ.surface_nodes.len());
}

// ---- bad surfaces, generated ----

/// An axis-aligned box of side `s` mm at `at`, outward wound (12 triangles).
fn cube(at: [f64; 3], s: f64) -> TriMesh {
    keyhole::engine::mesh::cuboid(at, [s; 3])
}

fn joined(a: TriMesh, b: TriMesh) -> TriMesh {
    let n = a.vertices.len();
    let mut m = a;
    m.vertices.extend(b.vertices);
    m.triangles.extend(b.triangles.into_iter().map(|t| t.map(|i| i + n)));
    m
}

/// The error loading `mesh` written as an OBJ file (mm) gives.
fn load_error(name: &str, mesh: &TriMesh) -> String {
    let path = std::env::temp_dir().join(format!("keyhole-organ-loading-{}-{name}.obj", std::process::id()));
    std::fs::write(&path, mesh.to_obj()).unwrap();
    let r = OrganSource { units: Units::Mm, ..source(path.clone()) }.build(4, 8.0, Attachment::default());
    std::fs::remove_file(&path).ok();
    let msg = r.err().unwrap_or_else(|| panic!("{name}: the bad mesh was accepted")).to_string();
    eprintln!("{name}: {msg}");
    assert!(msg.contains(&path.display().to_string()), "{name}: the message does not name the file: {msg}");
    msg
}

#[test]
fn the_good_cube_loads() {
    assert!(check_surface(&cube([0.0; 3], 60.0)).is_ok());
}

#[test]
fn an_open_surface_is_refused_with_its_boundary_edges() {
    let mut m = cube([0.0; 3], 60.0);
    m.triangles.pop();
    let msg = load_error("open", &m);
    assert!(msg.contains("not closed") && msg.contains("3 edges belong to one triangle only"), "{msg}");
}

#[test]
fn a_non_manifold_edge_is_refused_with_the_edge() {
    // A fin on edge 0–1: that edge then has three triangles.
    let mut m = cube([0.0; 3], 60.0);
    m.vertices.push([30.0, -30.0, 0.0]);
    m.triangles.push([0, 1, 8]);
    let msg = load_error("non-manifold", &m);
    assert!(msg.contains("not manifold: edge") && msg.contains("is shared by 3 triangles"), "{msg}");
}

#[test]
fn a_non_manifold_vertex_is_refused_with_the_vertex() {
    // Two boxes touching at one corner: vertex 7 of the first is vertex 0 of the second.
    let a = cube([0.0; 3], 60.0);
    let mut b = cube([60.0; 3], 60.0);
    b.vertices.remove(0);
    let n = a.vertices.len();
    let mut m = a;
    m.vertices.extend(b.vertices);
    m.triangles.extend(b.triangles.into_iter().map(|t| t.map(|i| if i == 0 { 7 } else { i - 1 + n })));
    let msg = load_error("non-manifold-vertex", &m);
    assert!(msg.contains("not manifold at vertex") && msg.contains("2 separate fans"), "{msg}");
}

#[test]
fn an_inconsistently_wound_surface_is_refused_with_the_edges() {
    let mut m = cube([0.0; 3], 60.0);
    m.triangles[0].swap(1, 2);
    let msg = load_error("inconsistent", &m);
    assert!(msg.contains("inconsistent orientation") && msg.contains("3 edges"), "{msg}");
}

#[test]
fn an_inside_out_surface_is_refused_with_its_volume() {
    let mut m = cube([0.0; 3], 60.0);
    m.triangles.iter_mut().for_each(|t| t.swap(1, 2));
    let msg = load_error("inside-out", &m);
    assert!(msg.contains("inside out") && msg.contains("-2.16e5"), "{msg}");
}

#[test]
fn a_degenerate_triangle_is_refused_with_the_triangle() {
    // Edge 0–1 split at a new vertex 8 (still closed), then a triangle with a repeated vertex.
    let mut m = cube([0.0; 3], 60.0);
    m.vertices.push([30.0, 0.0, 0.0]);
    m.triangles[0] = [0, 2, 8];
    m.triangles.push([8, 2, 1]);
    m.triangles[4] = [0, 8, 4];
    m.triangles.push([8, 1, 4]);
    m.triangles.push([0, 8, 8]);
    let msg = load_error("degenerate", &m);
    assert!(msg.contains("1 degenerate triangles") && msg.contains("triangle 14"), "{msg}");
}

#[test]
fn a_self_intersecting_surface_is_refused_with_a_crossing_pair() {
    // Two closed boxes, one passing through the other.
    let m = joined(cube([0.0; 3], 60.0), cube([30.0, 20.0, 20.0], 60.0));
    let msg = load_error("self-intersecting", &m);
    assert!(msg.contains("intersects itself") && msg.contains("pairs of triangles cross"), "{msg}");
}

#[test]
fn a_too_large_surface_is_refused_with_its_counts() {
    let m = TriMesh {
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2]; MAX_SURFACE_TRIANGLES + 1],
    };
    let msg = check_surface(&m).unwrap_err().to_string();
    assert!(msg.contains("too large") && msg.contains(&format!("{} triangles", MAX_SURFACE_TRIANGLES + 1)), "{msg}");
}

#[test]
fn an_attachment_off_the_surface_is_refused() {
    let r = OrganSource { attach: Some([5.0, 5.0, 5.0]), ..source(spleen("female-closed.obj")) }.build(
        4,
        8.0,
        Attachment::default(),
    );
    let msg = r.err().expect("an attachment 5 m away is refused").to_string();
    assert!(msg.contains("holds 0 capsule nodes") && msg.contains("--attach-radius"), "{msg}");
}
