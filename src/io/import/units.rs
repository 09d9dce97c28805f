//! Physical units of export columns: recognising a unit as written by a
//! testing machine (`N`, `mN`, `kN`, `gf`, `kgf`, `lbf`; `mm`, `µm`, `um`,
//! `m`, `in`; `s`, `ms`, `min`, …) and the factor to the recording's units
//! (s, mm, N). A unit we do not know is an error, never a guess.

/// What a column measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    Time,
    Length,
    Force,
}

impl Quantity {
    /// The recording's unit for this quantity.
    pub fn target(self) -> &'static str {
        match self {
            Quantity::Time => "s",
            Quantity::Length => "mm",
            Quantity::Force => "N",
        }
    }
}

/// A recognised unit: its canonical symbol and the factor that converts a
/// value in it to the recording's unit (s, mm or N).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub symbol: &'static str,
    pub quantity: Quantity,
    pub factor: f64,
}

/// Standard gravity (CGPM 1901), for gram-force and kilogram-force.
const G0: f64 = 9.806_65;
/// One pound-force in newtons (avoirdupois pound × standard gravity).
const LBF: f64 = 4.448_221_615_260_5;

const UNITS: &[(&[&str], &str, Quantity, f64)] = &[
    (&["s", "sec", "secs", "second", "seconds", "sek"], "s", Quantity::Time, 1.0),
    (&["ms", "msec"], "ms", Quantity::Time, 1e-3),
    (&["min", "mins", "minute", "minutes"], "min", Quantity::Time, 60.0),
    (&["h", "hr", "hour", "hours"], "h", Quantity::Time, 3600.0),
    (&["mm", "millimeter", "millimetre"], "mm", Quantity::Length, 1.0),
    (&["µm", "μm", "um", "micron", "microns", "micrometer", "micrometre"], "µm", Quantity::Length, 1e-3),
    (&["nm"], "nm", Quantity::Length, 1e-6),
    (&["cm"], "cm", Quantity::Length, 10.0),
    (&["m", "meter", "metre"], "m", Quantity::Length, 1e3),
    (&["in", "inch", "inches", "\""], "in", Quantity::Length, 25.4),
    (&["n", "newton", "newtons"], "N", Quantity::Force, 1.0),
    (&["mn"], "mN", Quantity::Force, 1e-3),
    (&["µn", "μn", "un"], "µN", Quantity::Force, 1e-6),
    (&["cn"], "cN", Quantity::Force, 1e-2),
    (&["kn"], "kN", Quantity::Force, 1e3),
    (&["gf", "g", "grf", "gram-force", "gramforce", "grams"], "gf", Quantity::Force, G0 * 1e-3),
    (&["mgf"], "mgf", Quantity::Force, G0 * 1e-6),
    (&["kgf", "kg", "kp"], "kgf", Quantity::Force, G0),
    (&["lbf", "lb", "lbs", "pound", "pounds"], "lbf", Quantity::Force, LBF),
];

/// Recognises a unit as written in a header or units row: surrounding
/// brackets, spaces and a trailing dot are ignored; the `mN`/`MN` case
/// matters only where it must (mega-newtons are refused, not guessed).
pub fn parse_unit(text: &str) -> Option<Unit> {
    let t = strip_brackets(text);
    if t == "MN" || t == "Mm" {
        return None;
    }
    let lower = t.to_lowercase();
    let lower = lower.trim_end_matches('.');
    UNITS.iter().find(|(names, ..)| names.contains(&lower)).map(|&(_, symbol, quantity, factor)| Unit {
        symbol,
        quantity,
        factor,
    })
}

/// `(mm)`, `[mm]`, ` mm ` → `mm`.
pub fn strip_brackets(text: &str) -> &str {
    let mut t = text.trim();
    loop {
        let inner = t
            .strip_prefix('(')
            .and_then(|r| r.strip_suffix(')'))
            .or_else(|| t.strip_prefix('[').and_then(|r| r.strip_suffix(']')))
            .or_else(|| t.strip_prefix('{').and_then(|r| r.strip_suffix('}')));
        match inner {
            Some(i) => t = i.trim(),
            None => return t,
        }
    }
}

/// Whether a cell of a units row looks like a unit (known or not): empty,
/// bracketed (`(N)`, `[lbs.]`), a known unit, or a dimensionless mark
/// (`%`, `-`) or rate (`mm/min`).
pub fn looks_like_unit(text: &str) -> bool {
    let t = text.trim();
    t.is_empty()
        || (t.starts_with('(') && t.ends_with(')'))
        || (t.starts_with('[') && t.ends_with(']'))
        || parse_unit(t).is_some()
        || ["%", "-", "‰", "1"].contains(&t)
        || (t.len() <= 8 && t.contains('/') && !t.chars().any(|c| c.is_ascii_digit()))
}

/// Splits a header into its name and the unit written in it:
/// `Load (N)`, `Load [N]`, `Fz, gf`, `Force_N`, `Temps d'essai en s`.
/// A `_suffix` or `, suffix` counts only when it is a known unit.
pub fn split_header(header: &str) -> (String, Option<String>) {
    let h = header.trim();
    for (open, close) in [('(', ')'), ('[', ']')] {
        if h.ends_with(close) {
            if let Some(start) = h.rfind(open) {
                let name = h[..start].trim().trim_end_matches(',').trim();
                let unit = h[start + 1..h.len() - 1].trim();
                // `Position (z)` names an axis, not a unit.
                let axis = unit.len() == 1 && unit.chars().all(|c| "xyzXYZ0123456789".contains(c));
                if !name.is_empty() && !unit.is_empty() && !axis && !unit.contains(' ') {
                    return (name.to_string(), Some(unit.to_string()));
                }
            }
        }
    }
    for sep in [", ", ",", " in ", "_", " "] {
        if let Some(i) = h.rfind(sep) {
            let unit = h[i + sep.len()..].trim();
            let name = h[..i].trim();
            if !name.is_empty() && parse_unit(unit).is_some() {
                return (name.to_string(), Some(unit.to_string()));
            }
        }
    }
    (h.to_string(), None)
}

/// `--units s,mm,N`: the time, length and force units, in that order.
pub fn parse_units_flag(text: &str) -> Result<[Unit; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("--units `{text}`: give three units TIME,LENGTH,FORCE, e.g. --units s,mm,N"));
    }
    let mut out = Vec::with_capacity(3);
    for (part, want) in parts.iter().zip([Quantity::Time, Quantity::Length, Quantity::Force]) {
        match parse_unit(part) {
            Some(u) if u.quantity == want => out.push(u),
            Some(u) => {
                return Err(format!(
                    "--units `{text}`: `{part}` is a {:?} unit but position {} is {:?} (order: TIME,LENGTH,FORCE)",
                    u.quantity,
                    out.len() + 1,
                    want
                ))
            }
            None => return Err(format!("--units `{text}`: unknown unit `{part}` (known: {})", known_units())),
        }
    }
    Ok([out[0], out[1], out[2]])
}

/// The symbols this module knows, for messages.
pub fn known_units() -> String {
    UNITS.iter().map(|(_, s, ..)| *s).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_unit_converts_to_the_recording_units() {
        let cases = [
            ("N", 1.0),
            ("mN", 1e-3),
            ("kN", 1e3),
            ("gf", 9.80665e-3),
            ("kgf", 9.80665),
            ("lbf", 4.4482216152605),
            ("mm", 1.0),
            ("µm", 1e-3),
            ("um", 1e-3),
            ("m", 1e3),
            ("in", 25.4),
            ("s", 1.0),
            ("ms", 1e-3),
            ("min", 60.0),
            ("(N)", 1.0),
            ("[mm]", 1.0),
        ];
        for (text, factor) in cases {
            let u = parse_unit(text).unwrap_or_else(|| panic!("{text} not recognised"));
            assert!((u.factor - factor).abs() <= 1e-12 * factor, "{text}: {} vs {factor}", u.factor);
        }
        assert!(parse_unit("furlong").is_none());
        assert!(parse_unit("MN").is_none(), "mega-newtons are refused, not read as mN");
        assert!(parse_unit("%").is_none());
    }

    #[test]
    fn headers_split_into_name_and_unit() {
        assert_eq!(split_header("Load (N)"), ("Load".into(), Some("N".into())));
        assert_eq!(split_header("Fz, gf"), ("Fz".into(), Some("gf".into())));
        assert_eq!(split_header("Position (z), mm"), ("Position (z)".into(), Some("mm".into())));
        assert_eq!(split_header("Force_N"), ("Force".into(), Some("N".into())));
        assert_eq!(split_header("Standardkraft"), ("Standardkraft".into(), None));
        assert_eq!(split_header("Time"), ("Time".into(), None));
    }

    #[test]
    fn the_units_flag_wants_time_length_force() {
        let [t, l, f] = parse_units_flag("ms, um ,kN").unwrap();
        assert_eq!((t.symbol, l.symbol, f.symbol), ("ms", "µm", "kN"));
        assert!(parse_units_flag("mm,s,N").unwrap_err().contains("TIME,LENGTH,FORCE"));
        assert!(parse_units_flag("s,mm,stone").unwrap_err().contains("`stone`"));
    }
}
