//! The bundled spleen: a procedural shape (the unit sphere under a smooth
//! bijection of space), so that the project ships no third-party anatomy.

use crate::engine::mesh::{refine_on_unit_sphere, TriMesh};
use crate::math::{norm, scale, V3};

use super::check::normalise;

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
pub(super) fn spleen_point(u: V3) -> V3 {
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
