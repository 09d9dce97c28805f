//! What the renderer needs of a camera: lens, view direction, image up and
//! field of view. The laparoscope that steers it (port, optics, pan, roll,
//! zoom) is [`crate::sim::controls::Laparoscope`].

use glam::{DVec3, Mat4, Vec3};

/// A camera as the renderer needs it, whoever steers it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    pub eye: DVec3,
    /// Unit view direction.
    pub look: DVec3,
    /// Unit image up, perpendicular to `look`.
    pub up: DVec3,
    /// Vertical field of view (rad).
    pub fov_y: f64,
}

impl From<&crate::sim::controls::Laparoscope> for View {
    /// The laparoscope's view: through its optics (0° or 30° off the shaft).
    fn from(s: &crate::sim::controls::Laparoscope) -> Self {
        View { eye: s.eye(), look: s.view_direction(), up: s.up(), fov_y: s.fov_y }
    }
}

/// Near and far clip distances (mm): the lens sees from 2 mm to 2 m.
const NEAR: f32 = 2.0;
const FAR: f32 = 2000.0;

impl View {
    /// Combined view-projection matrix for an image of this aspect ratio
    /// (wgpu clip space: depth 0..1, y up).
    pub fn view_proj(&self, aspect: f64) -> Mat4 {
        let view = glam::camera::rh::view::look_to_mat4(self.eye.as_vec3(), self.look.as_vec3(), self.up.as_vec3());
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y as f32, aspect.max(1e-3) as f32, NEAR, FAR);
        proj * view
    }

    /// Projects world point `p` to pixel coordinates (x right, y down) in a
    /// `width`×`height` image; `None` behind the lens.
    pub fn project(&self, p: DVec3, width: u32, height: u32) -> Option<(f64, f64)> {
        let clip = self.view_proj(width as f64 / height as f64) * p.as_vec3().extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = Vec3::new(clip.x, clip.y, clip.z) / clip.w;
        Some(((ndc.x as f64 + 1.0) * 0.5 * width as f64, (1.0 - ndc.y as f64) * 0.5 * height as f64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::controls::{Laparoscope, Optics};

    fn scope() -> Laparoscope {
        Laparoscope::aimed(DVec3::new(0.0, -110.0, 140.0), DVec3::ZERO, 100.0).unwrap()
    }

    #[test]
    fn zero_degree_optics_see_the_target_at_the_image_centre_and_up_is_up() {
        let v = View::from(&scope());
        let (x, y) = v.project(DVec3::ZERO, 640, 480).unwrap();
        assert!((x - 320.0).abs() < 1e-2 && (y - 240.0).abs() < 1e-2, "{x} {y}");
        // A point above the target (world +z) is above it in the image.
        let (_, y_up) = v.project(DVec3::new(0.0, 0.0, 10.0), 640, 480).unwrap();
        assert!(y_up < y);
        assert!(v.project(v.eye - v.look * 10.0, 640, 480).is_none(), "behind the lens");
    }

    #[test]
    fn thirty_degree_optics_move_the_shaft_target_off_centre() {
        let mut s = scope();
        s.optics = Optics::Thirty;
        let v = View::from(&s);
        assert!((v.look.angle_between(s.direction) - 30f64.to_radians()).abs() < 1e-9);
        let (x, y) = v.project(DVec3::ZERO, 640, 480).unwrap();
        assert!((x - 320.0).abs() < 1e-2 && (y - 240.0).abs() > 50.0, "{x} {y}");
    }
}
