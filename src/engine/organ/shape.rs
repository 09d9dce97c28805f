//! The bundled spleen: a procedural shape (the unit sphere under a smooth
//! bijection of space), so that the project ships no third-party anatomy.

use crate::engine::mesh::{refine_on_unit_sphere, TriMesh};
use crate::math::{norm, scale, V3};

use super::check::normalise;

/// The bundled spleen's dimensions (mm unless said otherwise), each the
/// parameter of one of the maps of [`generate_spleen`].
struct SpleenShape {
    /// Half-length along x before bending: the organ is 110 mm long.
    half_length: f64,
    /// Half-width along y at mid-length.
    half_width: f64,
    /// Fraction by which the width grows linearly towards the +x pole,
    /// which makes the poles unequal as in the real organ (one broad, one
    /// narrow).
    width_taper: f64,
    /// Half-thickness along z before bending.
    half_thickness: f64,
    /// Rise of the mid-length over the poles along z: the crescent that
    /// makes the diaphragmatic (+z) face convex and the visceral (−z) face
    /// concave, as the organ wraps round the stomach under the diaphragm.
    arch: f64,
    /// Bow of the mid-length along y: the bean outline in plan, with the
    /// notched border on the −y side.
    bean: f64,
    /// Depth of the hilum groove in the visceral face at its centre.
    hilum_depth: f64,
    /// Gaussian half-width of the hilum groove across the organ.
    hilum_half_width: f64,
    /// Length scale of the groove's `exp(−(x/L)⁴)` window along the organ.
    hilum_half_length: f64,
}

/// The bundled spleen.
const SPLEEN: SpleenShape = SpleenShape {
    half_length: 55.0,
    half_width: 34.0,
    width_taper: 0.15,
    half_thickness: 18.0,
    arch: 14.0,
    bean: 10.0,
    hilum_depth: 9.0,
    hilum_half_width: 9.0,
    hilum_half_length: 30.0,
};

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
pub(super) fn spleen_point(u: V3) -> V3 {
    let k = &SPLEEN;
    let s = u[0];
    let x = k.half_length * s;
    let y = k.half_width * (1.0 + k.width_taper * s) * u[1];
    let mut z = k.half_thickness * u[2];
    let groove = (-(y / k.hilum_half_width).powi(2)).exp() * (-(x / k.hilum_half_length).powi(4)).exp();
    z += k.hilum_depth * groove * (1.0 - z / k.half_thickness) / 2.0;
    let bend = 1.0 - s * s;
    [x, y + k.bean * bend, z + k.arch * bend]
}

/// The unit icosahedron: 12 corners on the unit sphere, 20 faces wound outwards.
pub(super) fn icosahedron() -> (Vec<V3>, Vec<[usize; 3]>) {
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
///
/// The refinement is the capsules' ([`crate::engine::mesh::icosphere`]);
/// the base differs: the capsules' icosahedron stands on a vertex, this one
/// is [`icosahedron`], whose corners the graded mesh's grid keys name.
fn icosphere(level: usize) -> TriMesh {
    let (mut vertices, mut triangles) = icosahedron();
    refine_on_unit_sphere(&mut vertices, &mut triangles, level);
    TriMesh { vertices, triangles }
}
