use super::*;
use crate::engine::capsule::Capsule;
use crate::engine::mesh::annulus;
use crate::mechanics::material::FungDemiray;

#[test]
fn free_fall_is_exact_backward_euler() {
    // One free node tied by nothing: x1 = x0 + h v0 + h² g, v1 = v0 + h g.
    let mut sys = TissueSystem::new(&[false], vec![]).unwrap();
    let (mut x, mut v) = (vec![[0.0, 0.0, 10.0]], vec![[1.0, 0.0, 0.0]]);
    let g = [0.0, 0.0, -9810.0];
    let h = 0.002;
    sys.step(&mut x, &mut v, &[1e-3], h, g, 0.0, NewtonOptions::default()).unwrap();
    assert!((x[0][2] - (10.0 + h * h * g[2])).abs() < 1e-9);
    assert!((v[0][2] - h * g[2]).abs() < 1e-6 && (v[0][0] - 1.0).abs() < 1e-9);
}

#[test]
fn anchored_node_settles_to_static_sag() {
    // A node on a spring under gravity settles at m g / k below its anchor.
    let anchors = Anchors { nodes: vec![0], points: vec![[0.0; 3]], stiffness: 0.05 };
    let mut sys = TissueSystem::new(&[false], vec![Box::new(anchors)]).unwrap();
    let (mut x, mut v) = (vec![[0.0; 3]], vec![[0.0; 3]]);
    let m = 2e-3;
    for _ in 0..2000 {
        sys.step(&mut x, &mut v, &[m], 0.002, [0.0, 0.0, -9810.0], 20.0, NewtonOptions::default()).unwrap();
    }
    let sag = 1e-3 * m * 9810.0 / 0.05;
    assert!((x[0][2] + sag).abs() < 1e-6 * sag.max(1.0), "{} vs {}", x[0][2], -sag);
}

/// The clamped patch pushed by a stuck probe and stepped in time with
/// damping reaches the quasi-static equilibrium, with large and small
/// steps alike (no instability with the stiff exponential law).
#[test]
fn damped_dynamics_reaches_the_static_equilibrium_at_any_step() {
    let law = FungDemiray::new(0.174839, 10.0).unwrap();
    let (mesh, ring) = annulus(2.25, 22.35, 24);
    let last = *ring.iter().max().unwrap();
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last).collect();
    let d = 8.0;
    let start: Vec<V3> = mesh
        .vertices
        .iter()
        .zip(&ring)
        .map(|(p, &r)| {
            let rr = p[0].hypot(p[1]);
            [p[0], p[1], if r == 0 { d } else { d * (22.35 / rr).ln() / (22.35f64 / 2.25).ln() }]
        })
        .collect();
    let mut statics = TissueSystem::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
    let mut xs = start.clone();
    statics.equilibrate(&mut xs, NewtonOptions { force_tol: 1e-9, max_iterations: 80 }).unwrap();
    let mass = vec![1e-4; mesh.vertices.len()];
    for h in [0.001, 0.016, 0.1] {
        let mut sys = TissueSystem::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
        let (mut x, mut v) = (start.clone(), vec![[0.0; 3]; start.len()]);
        let mut last = None;
        for _ in 0..(2.0 / h) as usize {
            let r = sys
                .step(&mut x, &mut v, &mass, h, [0.0; 3], 30.0, NewtonOptions { force_tol: 1e-9, max_iterations: 40 })
                .unwrap();
            assert!(r.energy.is_finite() && r.iterations <= 40);
            last = Some(r);
        }
        let dev = x.iter().zip(&xs).flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs())).fold(0.0, f64::max);
        assert!(dev < 1e-4, "h = {h}: max deviation from equilibrium {dev:e} mm ({last:?})");
    }
}

/// Reusing factorisations across steps changes the cost, not the answer:
/// every step is still converged to the force tolerance.
#[test]
fn factorisation_reuse_gives_the_same_trajectory() {
    let law = FungDemiray::new(0.041384, 0.91093).unwrap();
    let (mesh, ring) = annulus(2.25, 22.35, 24);
    let last = *ring.iter().max().unwrap();
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last).collect();
    let mass = vec![1e-4; mesh.vertices.len()];
    let run = |reuse: bool| {
        let mut sys = TissueSystem::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap())]).unwrap();
        sys.set_reuse_factorisation(reuse);
        let mut x = mesh.vertices.clone();
        // Start slightly bulged so the membrane has out-of-plane stiffness.
        for (p, &r) in x.iter_mut().zip(&ring) {
            p[2] = 0.5 * (1.0 - r as f64 / last as f64);
        }
        let mut v = vec![[0.0; 3]; x.len()];
        for s in 1..=60 {
            let d = 0.5 + 4.0 * (s as f64 / 60.0);
            for (p, &r) in x.iter_mut().zip(&ring) {
                if r == 0 {
                    p[2] = d;
                }
            }
            let opts = NewtonOptions { force_tol: 1e-8, max_iterations: 60 };
            sys.step(&mut x, &mut v, &mass, 0.002, [0.0; 3], 10.0, opts).unwrap();
        }
        (x, sys.factorisations())
    };
    let (a, fa) = run(true);
    let (b, fb) = run(false);
    assert!(fa < fb, "reuse did not save factorisations: {fa} vs {fb}");
    let dev = a.iter().zip(&b).flat_map(|(p, q)| (0..3).map(move |i| (p[i] - q[i]).abs())).fold(0.0, f64::max);
    assert!(dev < 1e-5, "trajectories differ by {dev} mm");
}
