//! The sign convention: a keyhole recording has loading force and
//! indentation depth positive. Testing machines often report compression
//! as negative extension and load; `--invert auto` reads the direction from
//! the data (the sign of the force at its largest magnitude, and of the
//! displacement travelled to get there), `yes` negates both, `no` neither.

/// `--invert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Invert {
    #[default]
    Auto,
    Yes,
    No,
}

/// What was done to the signs, for the provenance lines.
#[derive(Debug, Clone, PartialEq)]
pub struct SignChange {
    pub force_negated: bool,
    pub displacement_negated: bool,
    pub how: String,
}

/// Applies `invert` in place and says what it did.
pub fn apply(invert: Invert, displacement: &mut [f64], force: &mut [f64]) -> SignChange {
    let (force_negated, displacement_negated, how) = match invert {
        Invert::Yes => (true, true, "--invert yes: force and displacement negated".to_string()),
        Invert::No => (false, false, "--invert no: signs as exported".to_string()),
        Invert::Auto => {
            let Some(peak) = peak_index(force) else {
                return SignChange { force_negated: false, displacement_negated: false, how: "no data".into() };
            };
            let f_neg = force[peak] < 0.0;
            let d_neg = displacement[peak] < displacement[0];
            let mut how = String::from("--invert auto: ");
            how.push_str(match (f_neg, d_neg) {
                (true, true) => "compression was exported as negative load and extension; both negated",
                (true, false) => "the load was negative at its largest magnitude; force negated",
                (false, true) => "the displacement decreased while loading; displacement negated",
                (false, false) => "loading force and displacement already positive; unchanged",
            });
            (f_neg, d_neg, how)
        }
    };
    if force_negated {
        force.iter_mut().for_each(|f| *f = -*f);
    }
    if displacement_negated {
        displacement.iter_mut().for_each(|d| *d = -*d);
    }
    SignChange { force_negated, displacement_negated, how }
}

/// Index of the largest |force| (the first, if several).
fn peak_index(force: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, f) in force.iter().enumerate() {
        if best.is_none_or(|b| f.abs() > force[b].abs()) {
            best = Some(i);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_makes_loading_positive_and_says_so() {
        let mut d = vec![0.0, -0.5, -1.0, -0.5];
        let mut f = vec![0.0, -1.0, -3.0, -1.0];
        let s = apply(Invert::Auto, &mut d, &mut f);
        assert!(s.force_negated && s.displacement_negated, "{s:?}");
        assert_eq!((d[2], f[2]), (1.0, 3.0));
        let s = apply(Invert::Auto, &mut d, &mut f);
        assert!(!s.force_negated && !s.displacement_negated);
        let s = apply(Invert::No, &mut d, &mut f);
        assert!(!s.force_negated);
        let s = apply(Invert::Yes, &mut d, &mut f);
        assert!(s.force_negated && f[2] == -3.0);
    }
}
