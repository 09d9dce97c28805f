//! Which rig a curve shows: the power of force against depth at small depth
//! separates a clamped membrane under a probe (≈ 3: the membrane stretches
//! as the square of its slope) from a rigid sphere (1.5, Hertz) or flat
//! punch (1, Sneddon) on a thick specimen. This module owns that evidence
//! and the verdict "the recording's stated geometry disagrees with its
//! curve" ([`mismatch`]), which `keyhole diagnose` reports as a note and
//! `keyhole fit` as a warning (issue 15). It fits no law.

use crate::identify::bulk_fit::small_depth_power;
use crate::io::recording::{BulkShape, Recording, Rig};
use std::fmt;

/// Fraction of the loading depth over which the small-depth power is taken.
pub const SMALL_DEPTH_FRACTION: f64 = 0.3;

/// The geometries the power tells apart, with their small-depth powers.
const GEOMETRIES: [(f64, &str); 3] = [(3.0, "indentation (membrane)"), (1.5, "bulk-sphere"), (1.0, "bulk-punch")];

/// A recording whose curve rises like another geometry's.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryMismatch {
    /// Measured log–log slope of force against depth at small depth.
    pub power: f64,
    /// What the recording says it is, and that geometry's power.
    pub stated: &'static str,
    pub stated_power: f64,
    /// The geometry whose power is nearest the measured one.
    pub nearest: &'static str,
    pub nearest_power: f64,
}

impl fmt::Display for GeometryMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "geometry: force grows as depth^{:.2} at small depth, as for {} (power {}), not {} (power {}); is the geometry right?",
            self.power, self.nearest, self.nearest_power, self.stated, self.stated_power
        )?;
        if self.stated_power == 3.0 && self.nearest_power < 3.0 {
            // A membrane under pre-tension rises linearly at small depth too.
            write!(f, " (a pre-tensioned membrane also rises about linearly at small depth: `pretension` is scored in the table)")?;
        }
        Ok(())
    }
}

/// The mismatch between `rec`'s stated geometry and the power of its
/// curve at small depth, if the power is nearer another geometry's; `None`
/// when they agree, for compression recordings, or when the curve has too
/// few positive points to measure a power.
pub fn mismatch(rec: &Recording) -> Option<GeometryMismatch> {
    let power = small_depth_power(&rec.displacement_mm, &rec.force_n, SMALL_DEPTH_FRACTION)?;
    let (stated_power, stated) = match rec.rig {
        Rig::Indentation => (3.0, "a clamped membrane"),
        Rig::Bulk(b) if b.shape == BulkShape::Sphere => (1.5, "a sphere on a thick specimen"),
        Rig::Bulk(_) => (1.0, "a flat punch on a thick specimen"),
        Rig::Compression { .. } => return None,
    };
    let (nearest_power, nearest) =
        GEOMETRIES.into_iter().min_by(|a, b| (a.0 - power).abs().total_cmp(&(b.0 - power).abs()))?;
    (nearest_power != stated_power).then_some(GeometryMismatch { power, stated, stated_power, nearest, nearest_power })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn curve(power: f64) -> Recording {
        let d: Vec<f64> = (1..=100).map(|i| 0.1 * i as f64).collect();
        let f: Vec<f64> = d.iter().map(|x| 0.01 * x.powf(power)).collect();
        Recording::new(2.25, 22.35, d, f)
    }

    /// A membrane-like cubic agrees with the membrane rig; a Hertz-like
    /// d^1.5 and a linear rise under the same rig are flagged with the
    /// geometry they resemble, the linear one with the pre-tension caveat.
    #[test]
    fn the_small_depth_power_names_the_geometry() {
        assert_eq!(mismatch(&curve(3.0)), None);
        let m = mismatch(&curve(1.5)).expect("a sphere-like curve under a membrane rig");
        assert_eq!((m.nearest, m.stated_power), ("bulk-sphere", 3.0));
        assert!((m.power - 1.5).abs() < 1e-9, "{m:?}");
        let text = mismatch(&curve(1.0)).expect("linear").to_string();
        assert!(text.contains("bulk-punch") && text.contains("pre-tensioned"), "{text}");
        let mut compression = curve(1.5);
        compression.rig = Rig::Compression { capsule_radius_mm: 1.0, prestretch: 1.0 };
        assert_eq!(mismatch(&compression), None);
    }
}
