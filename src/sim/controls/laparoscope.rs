//! The laparoscope: a camera through its own port, with 0° or 30° optics.

use super::handle::clamp_to_cone;
use super::PortLimits;
use glam::DVec3;

/// Laparoscope optics: the angle between the shaft and the view direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Optics {
    Zero,
    Thirty,
}

impl Optics {
    pub fn angle(self) -> f64 {
        match self {
            Optics::Zero => 0.0,
            Optics::Thirty => 30f64.to_radians(),
        }
    }
    pub fn toggled(self) -> Self {
        match self {
            Optics::Zero => Optics::Thirty,
            Optics::Thirty => Optics::Zero,
        }
    }
}

/// The laparoscope: a camera on a shaft through its own port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Laparoscope {
    pub pivot: DVec3,
    pub axis: DVec3,
    pub direction: DVec3,
    pub insertion: f64,
    pub roll: f64,
    pub optics: Optics,
    /// Vertical field of view (rad); laparoscopes see about 70°.
    pub fov_y: f64,
    pub limits: PortLimits,
}

impl Laparoscope {
    /// A scope through `pivot` looking at `target`, its lens `insertion` mm in.
    pub fn aimed(pivot: DVec3, target: DVec3, insertion: f64) -> Option<Self> {
        let axis = (target - pivot).try_normalize()?;
        let limits = PortLimits { insertion: (5.0, 250.0), jaw: (0.0, 0.0), max_angle: 50f64.to_radians() };
        Some(Self {
            pivot,
            axis,
            direction: axis,
            insertion: insertion.clamp(limits.insertion.0, limits.insertion.1),
            roll: 0.0,
            optics: Optics::Zero,
            fov_y: 70f64.to_radians(),
            limits,
        })
    }

    /// The lens (camera position).
    pub fn eye(&self) -> DVec3 {
        self.pivot + self.direction * self.insertion
    }

    /// The shaft frame: `(right, up)` perpendicular to the shaft, rolled by
    /// `roll`; at roll 0, up is the world +z projected off the shaft.
    fn shaft_frame(&self) -> (DVec3, DVec3) {
        let d = self.direction;
        let up0 = (DVec3::Z - d * d.z).try_normalize().unwrap_or_else(|| d.any_orthonormal_vector());
        let right0 = d.cross(up0);
        let (s, c) = self.roll.sin_cos();
        (right0 * c + up0 * s, up0 * c - right0 * s)
    }

    /// Where the camera looks: the shaft direction tilted by the optics
    /// angle towards the scope's "down" (an angled scope looks obliquely
    /// down off its axis when held with the light post up).
    pub fn view_direction(&self) -> DVec3 {
        let (_, up) = self.shaft_frame();
        let a = self.optics.angle();
        (self.direction * a.cos() - up * a.sin()).normalize()
    }

    /// Camera up vector (perpendicular to the view direction).
    pub fn up(&self) -> DVec3 {
        let (right, _) = self.shaft_frame();
        right.cross(self.view_direction()).normalize()
    }

    pub fn right(&self) -> DVec3 {
        self.view_direction().cross(self.up()).normalize()
    }

    /// Pivots the scope about its port: `yaw` turns the view right, `pitch`
    /// up (rad), within the port's cone.
    pub fn pan(&mut self, yaw: f64, pitch: f64) {
        let (right, up) = self.shaft_frame();
        let d = (self.direction + right * yaw.tan() + up * pitch.tan()).normalize();
        self.direction = clamp_to_cone(d, self.axis, self.limits.max_angle);
    }

    pub fn rotate(&mut self, rad: f64) {
        if rad == 0.0 {
            return;
        }
        self.roll = (self.roll + rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    }

    pub fn zoom(&mut self, mm: f64) {
        self.insertion = (self.insertion + mm).clamp(self.limits.insertion.0, self.limits.insertion.1);
    }
}
