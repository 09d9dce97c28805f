//! The laparoscope's light: a spot light at the scope's distal tip, the
//! only light in the abdomen.
//!
//! A laparoscope carries its light through a fibre bundle that ends in a
//! ring round the lens (on a 10 mm scope, at about 3.5 mm from the optical
//! axis), and on angled optics the fibres end on the angled face too, so
//! the light points where the view points. The beam is a cone that is
//! bright in the middle and falls off towards its edge, and the light
//! falls off with distance, so near tissue is bright and the cavity fades
//! into the dark. Because the light sits so close to the lens, the shadow an
//! instrument casts lies almost behind the instrument as the camera sees
//! it: a thin dark fringe below the shaft that closes onto the instrument as
//! its tip nears the tissue, the depth cue laparoscopic trainers teach.
//! This type holds that light and the projection the shadow map is drawn
//! with ([`ScopeLight::view_proj`]).

use super::camera::View;
use glam::{DVec3, Mat4};

/// Distance of the light's fibre ring from the optical axis (mm).
pub const FIBRE_OFFSET_MM: f64 = 3.5;
/// Half-angle of the beam's bright core (rad).
pub const INNER_HALF_ANGLE: f64 = 0.45;
/// Half-angle beyond which the beam gives no light (rad): wider than the
/// 70° field of view's half-diagonal (about 44°), so the image's corners
/// are dim but lit, as with a real scope.
pub const OUTER_HALF_ANGLE: f64 = 1.0;
/// Intensity at the lens (the shader's distance fall-off is 1 there).
pub const INTENSITY: f64 = 1.5;

/// Near and far planes of the shadow map's projection (mm).
const SHADOW_NEAR: f32 = 1.0;
const SHADOW_FAR: f32 = 1000.0;

/// The scope's spot light for one view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScopeLight {
    /// Where the light leaves the scope (mm).
    pub position: DVec3,
    /// Unit direction of the beam's axis.
    pub direction: DVec3,
    /// Unit vector perpendicular to `direction` (the image's up).
    pub up: DVec3,
    pub inner: f64,
    pub outer: f64,
    pub intensity: f64,
}

impl ScopeLight {
    /// The light of the scope seen through `view`: on the fibre ring above
    /// the lens, along the view direction.
    pub fn of(view: &View) -> Self {
        ScopeLight {
            position: view.eye + view.up * FIBRE_OFFSET_MM,
            direction: view.look,
            up: view.up,
            inner: INNER_HALF_ANGLE,
            outer: OUTER_HALF_ANGLE,
            intensity: INTENSITY,
        }
    }

    /// The beam's angular weight at world point `p`: 1 inside the core,
    /// 0 outside the cone, a smooth step between (what the shader does).
    pub fn cone(&self, p: DVec3) -> f64 {
        let Some(to_p) = (p - self.position).try_normalize() else { return 1.0 };
        let c = to_p.dot(self.direction);
        let (lo, hi) = (self.outer.cos(), self.inner.cos());
        let t = ((c - lo) / (hi - lo)).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }

    /// View-projection of the shadow map: a square perspective from the
    /// light covering its whole cone (wgpu clip space, depth 0..1).
    pub fn view_proj(&self) -> Mat4 {
        let view =
            glam::camera::rh::view::look_to_mat4(self.position.as_vec3(), self.direction.as_vec3(), self.up.as_vec3());
        let proj =
            glam::camera::rh::proj::directx::perspective((2.0 * self.outer) as f32, 1.0, SHADOW_NEAR, SHADOW_FAR);
        proj * view
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> View {
        View { eye: DVec3::new(0.0, -100.0, 80.0), look: DVec3::Y, up: DVec3::Z, fov_y: 70f64.to_radians() }
    }

    #[test]
    fn the_light_sits_on_the_fibre_ring_and_points_where_the_scope_looks() {
        let l = ScopeLight::of(&view());
        assert!(((l.position - view().eye).length() - FIBRE_OFFSET_MM).abs() < 1e-12);
        assert_eq!(l.direction, DVec3::Y);
        // Full light on the axis, none behind the lens, a smooth edge.
        assert_eq!(l.cone(l.position + DVec3::Y * 50.0), 1.0);
        assert_eq!(l.cone(l.position - DVec3::Y * 50.0), 0.0);
        let at = |a: f64| l.cone(l.position + 50.0 * DVec3::new(a.sin(), a.cos(), 0.0));
        assert_eq!(at(0.5 * INNER_HALF_ANGLE), 1.0);
        let mid = at(0.5 * (INNER_HALF_ANGLE + OUTER_HALF_ANGLE));
        assert!(mid > 0.2 && mid < 0.8, "{mid}");
        assert_eq!(at(OUTER_HALF_ANGLE + 0.01), 0.0);
        // The image's corners (70° vertical field, 16:9) are dim but lit.
        let half_diag = ((35f64.to_radians().tan() * 16.0 / 9.0).hypot(35f64.to_radians().tan())).atan();
        let corner = at(half_diag);
        assert!(corner > 0.0 && corner < 1.0, "{corner}");
    }

    #[test]
    fn the_shadow_projection_maps_the_beam_into_the_map() {
        let l = ScopeLight::of(&view());
        let m = l.view_proj();
        let clip = |p: DVec3| {
            let c = m * p.as_vec3().extend(1.0);
            c.truncate() / c.w
        };
        let ahead = clip(l.position + DVec3::Y * 60.0);
        assert!(ahead.x.abs() < 1e-5 && ahead.y.abs() < 1e-5 && (0.0..1.0).contains(&ahead.z), "{ahead}");
        // Up in the world is up in the map; nearer is shallower.
        assert!(clip(l.position + DVec3::new(0.0, 60.0, 10.0)).y > 0.0);
        assert!(clip(l.position + DVec3::Y * 30.0).z < ahead.z);
        // A point just inside the cone's edge is inside the map.
        let a = OUTER_HALF_ANGLE - 0.01;
        let edge = clip(l.position + 60.0 * DVec3::new(a.sin(), a.cos(), 0.0));
        assert!(edge.x.abs() <= 1.0, "{edge}");
    }
}
