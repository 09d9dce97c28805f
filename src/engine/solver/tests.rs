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

/// A floor at a shared height pushing membrane points up: a penalty on the
/// nodes and on the edge midpoints, switching on and off like instrument
/// contact (and [`ForceField::low_rank`] like it).
struct Floor {
    points: Vec<(Vec<usize>, Vec<f64>)>,
    level: std::sync::Arc<std::sync::RwLock<f64>>,
    k: f64,
}

impl Floor {
    fn eval(&self, x: &[V3], mut grad: Option<&mut [V3]>, mut hess: Option<&mut HessianSink>) -> f64 {
        let level = *self.level.read().unwrap();
        let mut e = 0.0;
        for (s, (nodes, w)) in self.points.iter().enumerate() {
            let depth = level - nodes.iter().zip(w).map(|(&n, w)| w * x[n][2]).sum::<f64>();
            if depth <= 0.0 {
                continue;
            }
            e += 0.5 * self.k * depth * depth;
            if let Some(g) = grad.as_deref_mut() {
                for (&n, w) in nodes.iter().zip(w) {
                    g[n][2] -= self.k * depth * w;
                }
            }
            if let Some(h) = hess.as_deref_mut() {
                let m = 3 * nodes.len();
                let mut block = vec![0.0; m * m];
                for a in 0..nodes.len() {
                    for b in 0..nodes.len() {
                        block[(3 * a + 2) * m + 3 * b + 2] = self.k * w[a] * w[b];
                    }
                }
                h.add_stencil(s, &block);
            }
        }
        e
    }
}

impl ForceField for Floor {
    fn stencils(&self) -> Vec<Vec<usize>> {
        self.points.iter().map(|p| p.0.clone()).collect()
    }
    fn energy(&self, x: &[V3]) -> Result<f64, EngineError> {
        Ok(self.eval(x, None, None))
    }
    fn accumulate(&self, x: &[V3], grad: &mut [V3], hess: Option<&mut HessianSink>) -> Result<f64, EngineError> {
        Ok(self.eval(x, Some(grad), hess))
    }
    fn low_rank(&self) -> bool {
        true
    }
}

/// The contact-aware reuse (a reused factor corrected for the contact
/// points that came or went, `low_rank`) changes the cost, not the answer:
/// with a floor rising under a clamped membrane and falling again, every
/// step lands where full Newton (no reuse) puts it, and the correction was
/// in use.
#[test]
fn a_step_with_contact_changing_lands_where_full_newton_does() {
    let law = FungDemiray::new(0.041384, 0.91093).unwrap();
    let (mesh, ring) = annulus(2.25, 22.35, 24);
    let last = *ring.iter().max().unwrap();
    let fixed: Vec<bool> = ring.iter().map(|&r| r == 0 || r == last).collect();
    let mass = vec![1e-4; mesh.vertices.len()];
    let mut edges: Vec<[usize; 2]> = mesh
        .triangles
        .iter()
        .flat_map(|t| (0..3).map(move |k| [t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3])]))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    let points: Vec<(Vec<usize>, Vec<f64>)> = (0..mesh.vertices.len())
        .map(|n| (vec![n], vec![1.0]))
        .chain(edges.iter().map(|e| (e.to_vec(), vec![0.5, 0.5])))
        .collect();
    let run = |reuse: bool, correction: bool| {
        let level = std::sync::Arc::new(std::sync::RwLock::new(-1.0));
        let floor = Floor { points: points.clone(), level: level.clone(), k: 0.5 };
        let mut sys =
            TissueSystem::new(&fixed, vec![Box::new(Capsule::new(&law, &mesh).unwrap()), Box::new(floor)]).unwrap();
        sys.set_reuse_factorisation(reuse);
        sys.set_low_rank_correction(correction);
        let mut x = mesh.vertices.clone();
        for (p, &r) in x.iter_mut().zip(&ring) {
            p[2] = 0.5 * (1.0 - r as f64 / last as f64);
        }
        let mut v = vec![[0.0; 3]; x.len()];
        let mut states = vec![];
        for s in 1..=80 {
            // Up from below the membrane to 0.35 mm (the contact front moves
            // in from the clamped rim), then down again (points leave).
            *level.write().unwrap() = 0.35 * (std::f64::consts::PI * s as f64 / 60.0).sin();
            let opts = NewtonOptions { force_tol: 1e-8, max_iterations: 60 };
            sys.step(&mut x, &mut v, &mass, 0.002, [0.0; 3], 10.0, opts).unwrap();
            states.push(x.clone());
        }
        (states, sys.factorisations(), sys.timings())
    };
    let (corrected, f_corrected, t_corrected) = run(true, true);
    let (full, f_full, _) = run(false, false);
    let (_, f_plain, _) = run(true, false);
    println!("factorisations: corrected reuse {f_corrected}, plain reuse {f_plain}, full Newton {f_full}");
    assert!(t_corrected.corrected_solves > 0, "the correction was never applied");
    let dev = corrected
        .iter()
        .zip(&full)
        .flat_map(|(a, b)| a.iter().zip(b).flat_map(|(p, q)| (0..3).map(move |i| (p[i] - q[i]).abs())))
        .fold(0.0, f64::max);
    assert!(dev < 1e-5, "trajectories differ by {dev} mm");
    assert!(f_corrected < f_full, "reuse did not save factorisations: {f_corrected} vs {f_full}");
    // The point of the correction: contact changes no longer force most refactorisations.
    assert!(f_corrected < f_plain, "the correction saved no factorisations: {f_corrected} vs {f_plain}");
}
