//! Input bounds in one place: the one error type for a number outside the
//! range it may take ([`BoundsError`], naming the quantity, its value and
//! the allowed range), the checks that build it ([`finite`], [`positive`],
//! [`in_range`], [`count_at_most`], ...), and the stated limits on sizes and
//! step counts ([`MAX_CURVE_POINTS`], [`MAX_TIME_STEPS`], ...) that keep every
//! allocation and every run bounded. A cross-layer vocabulary like
//! [`crate::math`]: the library checks its inputs with it before allocating
//! or solving, and the command line maps the quantity to the flag that set it.

/// A number outside the range it may take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{quantity} = {value} is outside the allowed range {allowed}")]
pub struct BoundsError {
    /// What the number is, as the caller names it (a flag, a field, a quantity).
    pub quantity: String,
    /// The value as given (`NaN`, `inf` and huge counts print as such).
    pub value: String,
    /// The allowed range in words, e.g. `(0, 1e6]` or `finite`.
    pub allowed: String,
}

impl BoundsError {
    pub fn new(quantity: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        BoundsError { quantity: quantity.into(), value: value.to_string(), allowed: allowed.into() }
    }

    /// The same error under another name for its quantity (the command line
    /// renames a library quantity to the flag that set it).
    pub fn named(mut self, quantity: impl Into<String>) -> Self {
        self.quantity = quantity.into();
        self
    }
}

/// Most points of one computed curve (a depth grid, an approach grid, a
/// printed profile): each is a boundary-value solve or a line of output, so
/// this keeps a run to minutes at worst.
pub const MAX_CURVE_POINTS: usize = 10_000;
/// Most time steps of one stepped scenario (ramp plus hold of the engine).
pub const MAX_TIME_STEPS: usize = 20_000;
/// Mesh resolution of the engine's clamped patch (nodes around a ring):
/// below the minimum a ring is no circle; the maximum (≈ 64 × the default's
/// 1,600 nodes) keeps the mesh within memory and a solve within minutes.
pub const PATCH_RESOLUTION_RANGE: (usize, usize) = (6, 512);
/// Width and height of a window or an offscreen image (px): below a few
/// pixels nothing can be seen, above 8,192 a GPU's usual 2D texture limit
/// (wgpu's default `max_texture_dimension_2d`) refuses the surface.
pub const IMAGE_SIZE_RANGE_PX: (usize, usize) = (16, 8192);
/// Threads for the tissue engine's element loops.
pub const ENGINE_THREADS_RANGE: (usize, usize) = (1, 256);
/// Most frames of a bounded simulator run (about two days at 60 frames a
/// second): more is no bound.
pub const MAX_FRAMES: usize = 10_000_000;
/// Longest bounded simulator run (s of wall clock; about eleven days).
pub const RUN_SECONDS_RANGE: (f64, f64) = (1e-3, 1e6);
/// Most cases of each kind (single, compound) in one blind evaluation of
/// the diagnosis (a case takes about a second: this is a day's run).
pub const MAX_EVALUATION_CASES: usize = 100_000;
/// Most samples of one synthetic recording.
pub const MAX_SAMPLES: usize = 1_000_000;
/// Relative tolerance of a solver: tighter than double precision cannot be
/// met, looser than 1e-2 is no solution.
pub const RTOL_RANGE: (f64, f64) = (1e-14, 1e-2);
/// Length scales of the rigs (mm): from a picometre (the point-load limit of
/// the diagnosis's plate model) to ten metres.
pub const LENGTH_RANGE_MM: (f64, f64) = (1e-9, 1e4);
/// Force magnitudes a recording may have (N): the largest |F| of a fitted
/// recording must lie here, so squares and sums of squares stay finite and
/// far from underflow.
pub const FORCE_SCALE_RANGE_N: (f64, f64) = (1e-15, 1e6);

/// `value` must be finite.
pub fn finite(quantity: &str, value: f64) -> Result<f64, BoundsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(BoundsError::new(quantity, value, "finite"))
    }
}

/// `value` must be finite and > 0.
pub fn positive(quantity: &str, value: f64) -> Result<f64, BoundsError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(BoundsError::new(quantity, value, "finite and > 0"))
    }
}

/// `value` must be finite and ≥ 0.
pub fn non_negative(quantity: &str, value: f64) -> Result<f64, BoundsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(BoundsError::new(quantity, value, "finite and ≥ 0"))
    }
}

/// `value` must lie in the closed range `[lo, hi]` (NaN never does).
pub fn in_range(quantity: &str, value: f64, (lo, hi): (f64, f64)) -> Result<f64, BoundsError> {
    if value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(BoundsError::new(quantity, value, format!("[{lo:e}, {hi:e}]")))
    }
}

/// A count must lie in `[lo, hi]`.
pub fn count_in_range(quantity: &str, value: usize, (lo, hi): (usize, usize)) -> Result<usize, BoundsError> {
    if (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(BoundsError::new(quantity, value, format!("{lo} to {hi}")))
    }
}

/// A count must be at most `max`.
pub fn count_at_most(quantity: &str, value: usize, max: usize) -> Result<usize, BoundsError> {
    count_in_range(quantity, value, (0, max))
}

/// The number of whole steps of `step` in `span` (both finite, `step` > 0),
/// refused when it would exceed `max` — computed in floating point first,
/// so an absurd ratio never reaches an allocation or a cast.
pub fn steps_at_most(quantity: &str, span: f64, step: f64, max: usize) -> Result<usize, BoundsError> {
    let ratio = span / step;
    if !(ratio.is_finite() && ratio >= 0.0) || ratio > max as f64 {
        return Err(BoundsError::new(
            quantity,
            format!("{ratio:.4e} (span {span} / step {step})"),
            format!("at most {max} steps"),
        ));
    }
    Ok(ratio.floor() as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_check_names_the_quantity_value_and_range() {
        let e = positive("--step", f64::NAN).unwrap_err();
        assert_eq!(e.to_string(), "--step = NaN is outside the allowed range finite and > 0");
        assert!(finite("x", f64::INFINITY).is_err());
        assert!(non_negative("x", -0.1).is_err() && non_negative("x", 0.0).is_ok());
        assert!(in_range("x", f64::NAN, (0.0, 1.0)).is_err());
        assert_eq!(in_range("x", 1.0, (0.0, 1.0)).unwrap(), 1.0);
        let e = count_at_most("--points", usize::MAX, MAX_CURVE_POINTS).unwrap_err();
        assert!(e.to_string().contains("18446744073709551615") && e.to_string().contains("10000"), "{e}");
        assert!(count_in_range("--resolution", 5, PATCH_RESOLUTION_RANGE).is_err());
        assert!(steps_at_most("steps", 1.0, 1e-300, MAX_CURVE_POINTS).is_err());
        assert!(steps_at_most("steps", 1e300, 1.0, MAX_CURVE_POINTS).is_err());
        assert_eq!(steps_at_most("steps", 1.0, 0.25, MAX_CURVE_POINTS).unwrap(), 4);
        assert_eq!(e.clone().named("--other").quantity, "--other");
    }
}
