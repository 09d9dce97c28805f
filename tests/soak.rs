//! The abusive-instrument soak of `examples/soak.rs`, shortened (issue 14):
//! random 20 mm plunges, tips inside the organ, both instruments at one
//! point, grasp/release every step on the default spleen — no panic, no
//! NaN, no inverted tetrahedron, and the organ back at rest after release.
//! The full 10,000-step run: `cargo run --release --example soak`.

#[path = "../examples/soak.rs"]
#[allow(dead_code)]
mod soak_example;

#[test]
fn abusive_instruments_leave_the_organ_sound() {
    let f = soak_example::soak(40, 300, 7);
    eprintln!("{f:?}");
    assert_eq!(f.steps, 40);
    assert_eq!(f.non_finite_states, 0, "{f:?}");
    assert_eq!(f.inverted_tets, 0, "{f:?}");
    assert!(f.plunges > 0 && f.grasps > 0, "{f:?}");
    assert!(f.rest_error_mm < 0.05, "not back at rest: {f:?}");
}
