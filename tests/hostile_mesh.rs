//! The organ-mesh loader under hostile surfaces (issue 14): open,
//! non-manifold, inverted, degenerate, NaN-vertex, huge, self-intersecting
//! and randomly perturbed or re-indexed OBJ files are accepted as a valid
//! closed surface or refused with an error naming the file — never a panic.
//! Property cases have a fixed budget of 64.

use keyhole::engine::organ::{load_checked_surface, tetrahedralize};
use proptest::prelude::*;
use std::fmt::Write as _;

type V = [f64; 3];

/// A regular octahedron, outward-wound.
fn octahedron() -> (Vec<V>, Vec<[usize; 3]>) {
    let v =
        vec![[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
    let f = vec![[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]];
    (v, f)
}

fn obj(v: &[V], f: &[[usize; 3]]) -> String {
    let mut s = String::new();
    for p in v {
        writeln!(s, "v {} {} {}", p[0], p[1], p[2]).unwrap();
    }
    for t in f {
        writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    s
}

/// Loads `text` as `name.obj`: Ok(closed) or an error naming the file.
fn load(name: &str, text: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(format!("{name}.obj"));
    std::fs::write(&path, text).unwrap();
    match load_checked_surface(&path) {
        Ok((mesh, report)) => {
            assert!(mesh.vertices.iter().flatten().all(|c| c.is_finite()), "{name}: non-finite vertex accepted");
            assert!(report.volume_mm3.is_finite() && report.volume_mm3 > 0.0, "{name}: volume {}", report.volume_mm3);
            Ok(())
        }
        Err(e) => {
            let m = e.to_string();
            assert!(m.contains(&format!("{name}.obj")), "{name}: {m}");
            Err(m)
        }
    }
}

#[test]
fn the_octahedron_is_accepted_and_meshed() {
    let (v, f) = octahedron();
    load("octa", &obj(&v, &f)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("octa.obj");
    std::fs::write(&path, obj(&v, &f)).unwrap();
    let (mesh, _) = load_checked_surface(&path).unwrap();
    let tets = tetrahedralize(&mesh, 0.3).unwrap();
    assert!(!tets.tets.is_empty());
}

#[test]
fn each_kind_of_bad_surface_is_refused_naming_the_file() {
    let (v, f) = octahedron();
    // Open: one face missing.
    load("open", &obj(&v, &f[1..])).unwrap_err();
    // Non-manifold: an extra fin on edge 0–2.
    let mut fin_v = v.clone();
    fin_v.push([2.0, 2.0, 0.0]);
    let mut fin_f = f.clone();
    fin_f.push([0, 2, 6]);
    load("nonmanifold", &obj(&fin_v, &fin_f)).unwrap_err();
    // Inverted: every face wound inwards.
    let inv: Vec<[usize; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
    load("inverted", &obj(&v, &inv)).unwrap_err();
    // One face flipped: inconsistent winding.
    let mut one = f.clone();
    one[3] = [one[3][0], one[3][2], one[3][1]];
    load("flipped", &obj(&v, &one)).unwrap_err();
    // Degenerate: a vertex moved onto another.
    let mut deg = v.clone();
    deg[4] = deg[0];
    load("degenerate", &obj(&deg, &f)).unwrap_err();
    // NaN and infinite vertices.
    for (name, bad) in [("nan", f64::NAN), ("inf", f64::INFINITY)] {
        let mut w = v.clone();
        w[2][1] = bad;
        load(name, &obj(&w, &f)).unwrap_err();
    }
    // Self-intersecting: two octahedra overlapping in one file.
    let mut two_v = v.clone();
    two_v.extend(v.iter().map(|p| [p[0] + 0.5, p[1], p[2]]));
    let mut two_f = f.clone();
    two_f.extend(f.iter().map(|t| [t[0] + 6, t[1] + 6, t[2] + 6]));
    // Either refused or accepted as a closed surface: no panic, file named.
    let _ = load("selfintersecting", &obj(&two_v, &two_f));
    // Index out of range, junk, empty.
    load("index", &format!("{}f 1 2 99\n", obj(&v, &f))).unwrap_err();
    load("junk", "v 1 2\nf a b c\n\u{0}\u{1}").unwrap_err();
    load("empty", "").unwrap_err();
}

#[test]
fn a_huge_surface_is_refused_or_meshed_without_panic() {
    let (v, f) = octahedron();
    for scale in [1e150, 1e300, 1e-300] {
        let w: Vec<V> = v.iter().map(|p| p.map(|c| c * scale)).collect();
        let name = format!("huge{}", scale.log10() as i32);
        if load(&name, &obj(&w, &f)).is_ok() {
            // Accepted: tetrahedralising it at a proportionate spacing works or refuses.
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("h.obj");
            std::fs::write(&path, obj(&w, &f)).unwrap();
            let (mesh, _) = load_checked_surface(&path).unwrap();
            let _ = tetrahedralize(&mesh, 0.3 * scale);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random moves of vertices (including to NaN or 1e300) and random
    /// re-indexing of faces: accepted closed or refused, never a panic.
    #[test]
    fn perturbed_octahedra_never_panic(
        moves in proptest::collection::vec((0usize..6, 0usize..3, prop_oneof![
            Just(f64::NAN), Just(f64::INFINITY), Just(1e300), Just(0.0), -2.0f64..2.0
        ]), 0..4),
        reindex in proptest::collection::vec((0usize..8, 0usize..3, 0usize..9), 0..3),
    ) {
        let (mut v, mut f) = octahedron();
        for (i, c, x) in moves {
            v[i][c] = x;
        }
        for (t, k, n) in reindex {
            f[t][k] = n;
        }
        let _ = load("perturbed", &obj(&v, &f));
    }
}
