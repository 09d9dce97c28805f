//! An instrument handle moved through its trocar port (the fulcrum), within
//! the port's limits.

use crate::sim::instrument::TrocarPose;
use glam::DVec3;

/// How far a handle may move through its port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PortLimits {
    /// Insertion depth range, port to tip (mm).
    pub insertion: (f64, f64),
    /// Jaw opening range (rad).
    pub jaw: (f64, f64),
    /// Largest angle between the shaft and the port axis (rad).
    pub max_angle: f64,
}

impl Default for PortLimits {
    fn default() -> Self {
        Self { insertion: (10.0, 300.0), jaw: (0.0, 1.0), max_angle: 60f64.to_radians() }
    }
}

/// Shaft length between handle and port (mm): about half of a standard
/// 330 mm laparoscopic instrument is outside the abdominal wall.
pub const DEFAULT_LEVER: f64 = 150.0;

/// An instrument handle outside the body, its shaft through a trocar port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Handle {
    /// The port (fulcrum), world mm.
    pub pivot: DVec3,
    /// The port's axis into the body (unit): the neutral shaft direction.
    pub axis: DVec3,
    /// Current shaft direction into the body (unit).
    pub direction: DVec3,
    pub insertion: f64,
    pub roll: f64,
    pub jaw: f64,
    /// Length of shaft between the handle and the port (mm): the lever arm
    /// outside. The tip moves `insertion / lever` times the handle motion.
    pub lever: f64,
    pub limits: PortLimits,
}

impl Handle {
    /// A handle whose shaft points from `pivot` at `target`, the tip
    /// `insertion` mm inside. Its port axis is that direction.
    pub fn aimed(pivot: DVec3, target: DVec3, insertion: f64, limits: PortLimits) -> Option<Self> {
        let axis = (target - pivot).try_normalize()?;
        let mut h = Self { pivot, axis, direction: axis, insertion, roll: 0.0, jaw: 0.0, lever: DEFAULT_LEVER, limits };
        h.clamp();
        Some(h)
    }

    /// A handle holding `pose`, its port axis the pose's shaft direction.
    pub fn from_pose(pose: &TrocarPose, limits: PortLimits) -> Self {
        let mut h = Self {
            pivot: pose.pivot,
            axis: pose.direction,
            direction: pose.direction,
            insertion: pose.insertion,
            roll: pose.roll,
            jaw: pose.jaw,
            lever: DEFAULT_LEVER,
            limits,
        };
        h.clamp();
        h
    }

    pub fn pose(&self) -> TrocarPose {
        TrocarPose {
            pivot: self.pivot,
            direction: self.direction,
            insertion: self.insertion,
            roll: self.roll,
            jaw: self.jaw,
        }
    }

    /// Where the handle is (outside the body).
    pub fn handle_point(&self) -> DVec3 {
        self.pivot - self.direction * self.lever
    }

    /// Moves the handle by `delta` (mm; its component along the shaft is
    /// ignored — that is insertion) and pivots the shaft through the port:
    /// the tip moves opposite (fulcrum inversion). The shaft stays within
    /// `max_angle` of the port axis.
    pub fn move_handle(&mut self, delta: DVec3) {
        let lateral = delta - self.direction * delta.dot(self.direction);
        let handle = self.handle_point() + lateral;
        if let Some(p) = TrocarPose::from_handle(self.pivot, handle, self.insertion, self.roll, self.jaw) {
            self.direction = p.direction;
        }
        self.clamp();
    }

    pub fn insert(&mut self, mm: f64) {
        self.insertion += mm;
        self.clamp();
    }

    pub fn roll_by(&mut self, rad: f64) {
        if rad == 0.0 {
            return;
        }
        // Keep roll in (−π, π] so it never grows without bound.
        self.roll = (self.roll + rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    }

    pub fn set_jaw(&mut self, rad: f64) {
        self.jaw = rad;
        self.clamp();
    }

    /// Enforces the limits.
    fn clamp(&mut self) {
        let l = self.limits;
        self.insertion = self.insertion.clamp(l.insertion.0, l.insertion.1);
        self.jaw = self.jaw.clamp(l.jaw.0, l.jaw.1);
        self.direction = clamp_to_cone(self.direction, self.axis, l.max_angle);
    }
}

/// `direction` if within `max_angle` of `axis`, else the nearest direction
/// on the cone's rim.
pub(super) fn clamp_to_cone(direction: DVec3, axis: DVec3, max_angle: f64) -> DVec3 {
    let cos = direction.dot(axis).clamp(-1.0, 1.0);
    if cos.acos() <= max_angle {
        return direction;
    }
    let side = (direction - axis * cos).try_normalize().unwrap_or_else(|| axis.any_orthonormal_vector());
    axis * max_angle.cos() + side * max_angle.sin()
}
