//! The trocar pose: an instrument's pose through its port (fulcrum).

use glam::DVec3;
use parry3d_f64::math::Rotation;

/// Pose of an instrument through its port.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrocarPose {
    /// The port (fulcrum) in world coordinates (mm).
    pub pivot: DVec3,
    /// Unit shaft direction, from the port into the body.
    pub direction: DVec3,
    /// Distance from the port to the tip (mm).
    pub insertion: f64,
    /// Rotation about the shaft (rad).
    pub roll: f64,
    /// Grasper jaw opening angle (rad), 0 = closed.
    pub jaw: f64,
}

impl TrocarPose {
    /// The tip point.
    pub fn tip(&self) -> DVec3 {
        self.pivot + self.direction * self.insertion
    }

    /// A vertical port 100 mm above `point`, the tip `depth` mm below it
    /// (negative: above it).
    pub fn above(point: DVec3, depth: f64) -> Self {
        Self { pivot: point + DVec3::Z * 100.0, direction: DVec3::NEG_Z, insertion: 100.0 + depth, roll: 0.0, jaw: 0.0 }
    }

    /// The pose a handle at `handle` (outside the body) gives through the
    /// port: the shaft runs from the handle through the pivot, so the tip
    /// moves opposite to the handle (the fulcrum effect).
    pub fn from_handle(pivot: DVec3, handle: DVec3, insertion: f64, roll: f64, jaw: f64) -> Option<Self> {
        let direction = (pivot - handle).try_normalize()?;
        Some(Self { pivot, direction, insertion, roll, jaw })
    }

    /// Rotation taking parry's local +y axis to the shaft direction, then
    /// rolled about it.
    pub fn rotation(&self) -> Rotation {
        let align = Rotation::from_rotation_arc(DVec3::Y, self.direction);
        Rotation::from_axis_angle(self.direction, self.roll) * align
    }
}

impl TrocarPose {
    /// The pose a fraction `t` of the way from `self` to `other` (port,
    /// direction and insertion interpolated; used to sub-step fast motions).
    pub fn lerp(&self, other: &TrocarPose, t: f64) -> TrocarPose {
        let direction = self.direction.lerp(other.direction, t).try_normalize().unwrap_or(other.direction);
        TrocarPose {
            pivot: self.pivot.lerp(other.pivot, t),
            direction,
            insertion: self.insertion + t * (other.insertion - self.insertion),
            roll: self.roll + t * (other.roll - self.roll),
            jaw: self.jaw + t * (other.jaw - self.jaw),
        }
    }
}
