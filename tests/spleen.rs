//! The spleen scene: the bundled organ probed at several sites.

use glam::DVec3;
use keyhole::instrument::{Instrument, TipShape, TrocarPose};
use keyhole::material::FungDemiray;
use keyhole::scene::spleen::{probe_static, Attachment, Organ};
use keyhole::tissue::interior::Demiray3d;

#[test]
fn probing_the_bundled_spleen_is_monotone_and_elastic() {
    let started = std::time::Instant::now();
    let organ = Organ::bundled_spleen(4, 6.0, Attachment::default()).unwrap();
    let n = organ.tets.vertices.len();
    eprintln!(
        "spleen: {n} nodes, {} tets, {} capsule triangles, {} attached nodes",
        organ.tets.tets.len(),
        organ.tets.boundary.len(),
        organ.attached.len()
    );
    assert!(!organ.attached.is_empty());
    let capsule = FungDemiray::new(0.174839, 2.68764).unwrap();
    let interior = Demiray3d::spleen_default();
    let rest = organ.tets.vertices.clone();
    for site_x in [-30.0, 0.0, 30.0] {
        // The highest capsule node near x = site_x is where the probe lands.
        let top = *organ
            .surface_nodes
            .iter()
            .filter(|&&k| (rest[k][0] - site_x).abs() < 8.0 && rest[k][1].abs() < 8.0)
            .max_by(|&&a, &&b| rest[a][2].total_cmp(&rest[b][2]))
            .unwrap();
        let p = rest[top];
        let mut x = rest.clone();
        let mut last_force = 0.0;
        for depth in [1.0, 2.0, 3.0, 4.0, 5.0, 6.0] {
            let pivot = DVec3::new(p[0], p[1], p[2] + 100.0);
            let probe = Instrument {
                shape: TipShape::BallProbe { radius: 10.0 },
                pose: TrocarPose { pivot, direction: DVec3::NEG_Z, insertion: 100.0 + depth, roll: 0.0, jaw: 0.0 },
            };
            let (report, reactions) =
                probe_static(&organ, &capsule, interior, Attachment::default(), vec![probe], &mut x).unwrap();
            assert!(x.iter().flatten().all(|v| v.is_finite()));
            let force = reactions[0].force.z;
            eprintln!(
                "site x = {site_x:5.1}: depth {depth} mm: force {force:.4} N, {} contacts, {} Newton iterations",
                reactions[0].contacts, report.iterations
            );
            assert!(force > last_force, "force not monotone: {force} after {last_force}");
            last_force = force;
        }
        // Release: the organ returns to rest.
        let (_, reactions) = probe_static(&organ, &capsule, interior, Attachment::default(), vec![], &mut x).unwrap();
        assert!(reactions.is_empty());
        let back = x.iter().zip(&rest).flat_map(|(a, b)| (0..3).map(move |i| (a[i] - b[i]).abs())).fold(0.0, f64::max);
        assert!(back < 1e-3, "did not return to rest: {back} mm");
    }
    eprintln!("took {:.1} s", started.elapsed().as_secs_f64());
}
