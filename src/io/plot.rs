//! PNG figures: indentation curves with deformed profiles (like Figure 4.5 of
//! seed 000) and fits with their residuals (like Figures 4.2–4.4).
//!
//! This module owns only drawing; it takes plain numbers and never solves
//! anything. Files are drawn to a unique temporary name and committed by
//! [`crate::io::atomic`]; an existing file is replaced only when the caller
//! says so.

use super::atomic::{self, PendingFile, WriteError};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{path} exists; pass --force to overwrite it")]
    WouldOverwrite { path: PathBuf },
    #[error("{path}: plot file must end in .png")]
    NotPng { path: PathBuf },
    #[error("{path}: cannot draw the plot: {message}")]
    Draw { path: PathBuf, message: String },
    // The OS error is in the message, not also a `source` (printed twice).
    #[error("{path}: cannot write: {error}")]
    Write { path: PathBuf, error: std::io::Error },
}

/// One deformed profile: `(r, z)` points (mm) at probe depth `depth`.
pub struct ProfileCurve {
    pub depth: f64,
    pub points: Vec<(f64, f64)>,
}

/// Data for the fit figure.
pub struct FitFigure<'a> {
    pub title: String,
    /// Every recorded point `(d, f)`.
    pub data: &'a [(f64, f64)],
    /// The points the fit used.
    pub used: &'a [(f64, f64)],
    /// The fitted model on a fine grid.
    pub model: &'a [(f64, f64)],
    /// Residuals (model − data) at the used points.
    pub residuals: &'a [(f64, f64)],
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

fn bounds(points: impl Iterator<Item = (f64, f64)>) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let w = (b - a).abs().max(1e-9);
        (a - 0.04 * w, b + 0.04 * w)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// The figures' one typeface, DejaVu Sans 2.37 (Bitstream Vera licence,
/// `assets/fonts/LICENSE-DejaVu.txt`), compiled in: text is rasterised by
/// ab_glyph from these bytes, so a figure looks the same on every machine and
/// the build needs no fontconfig or freetype.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers [`FONT`] as plotters' `sans-serif` family (once per process).
fn register_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font("sans-serif", FontStyle::Normal, FONT)
                .map_err(|_| "the bundled font DejaVuSans.ttf is not a valid TrueType font".to_string())
        })
        .clone()
}

/// Draws to a fresh temporary file beside `path` and commits it through
/// [`crate::io::atomic`], so two figures drawn at once never share a file.
fn draw_png(
    path: &Path,
    overwrite: bool,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<(), String>,
) -> Result<(), PlotError> {
    if path.extension().and_then(|e| e.to_str()).map(|e| e.eq_ignore_ascii_case("png")) != Some(true) {
        return Err(PlotError::NotPng { path: path.into() });
    }
    let written = |e: WriteError| match e {
        WriteError::Exists => PlotError::WouldOverwrite { path: path.into() },
        WriteError::Io(error) => PlotError::Write { path: path.into(), error },
    };
    atomic::refuse_existing(path, overwrite).map_err(written)?;
    let fail = |message: String| PlotError::Draw { path: path.into(), message };
    register_font().map_err(fail)?;
    // The temporary name ends in .png: plotters picks the encoder by extension.
    let (pending, file) = PendingFile::create(path, ".png").map_err(|e| written(WriteError::Io(e)))?;
    drop(file);
    {
        let root = BitMapBackend::new(pending.path(), size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
        draw(&root).map_err(fail)?;
        root.present().map_err(|e| fail(e.to_string()))?;
    }
    pending.commit(overwrite).map_err(written)
}

/// A chart of two `f64` axes on a figure's bitmap.
type Chart<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

fn area_error(e: DrawingAreaErrorKind<<BitMapBackend as DrawingBackend>::ErrorType>) -> String {
    e.to_string()
}

/// A chart with the figures' margin and label areas (x labels 40 px, y labels 65 px).
fn chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
) -> Result<Chart<'a, 'b>, String> {
    ChartBuilder::on(area)
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(65)
        .build_cartesian_2d(x, y)
        .map_err(area_error)
}

/// A residual chart: `y` in `[−rmax, rmax]` with exponent labels.
fn residual_chart<'a, 'b>(
    area: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    x: std::ops::Range<f64>,
    rmax: f64,
    x_desc: &str,
    y_desc: &str,
) -> Result<Chart<'a, 'b>, String> {
    let mut c = chart(area, x, -rmax..rmax)?;
    c.configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .y_label_formatter(&|v| format!("{v:.1e}"))
        .draw()
        .map_err(area_error)?;
    Ok(c)
}

/// The series legend at `position`, framed, on a translucent white ground.
fn legend<'a, 'b: 'a>(c: &mut Chart<'a, 'b>, position: SeriesLabelPosition) -> Result<(), String> {
    c.configure_series_labels()
        .position(position)
        .border_style(BLACK)
        .background_style(WHITE.mix(0.8))
        .draw()
        .map_err(area_error)
}

/// Axis texts of a curve-plus-profiles figure.
struct Labels {
    curve_caption: &'static str,
    curve_x: &'static str,
    curve_y: &'static str,
    profile_caption: &'static str,
    profile_x: &'static str,
    profile_y: &'static str,
    /// Legend entry of a profile from its parameter (depth or approach).
    legend: fn(f64) -> String,
}

/// A force curve (left) and deformed meridians (right); with `probe_radius`
/// each meridian also shows the probe face it is stuck to.
fn curve_and_profiles(
    path: &Path,
    overwrite: bool,
    title: &str,
    labels: &Labels,
    curve: &[(f64, f64)],
    profiles: &[ProfileCurve],
    probe_radius: Option<f64>,
) -> Result<(), PlotError> {
    draw_png(path, overwrite, (1400, 600), |root| {
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        let root = root.titled(title, ("sans-serif", 24)).map_err(e)?;
        let (left, right) = root.split_horizontally(620);
        let ((x0, x1), (y0, y1)) = bounds(curve.iter().copied());
        let mut c = ChartBuilder::on(&left)
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .caption(labels.curve_caption, ("sans-serif", 20))
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        c.configure_mesh().x_desc(labels.curve_x).y_desc(labels.curve_y).draw().map_err(e)?;
        c.draw_series(LineSeries::new(curve.iter().copied(), PALETTE[0].stroke_width(2))).map_err(e)?;

        let all = profiles.iter().flat_map(|p| p.points.iter().copied()).chain([(0.0, 0.0)]);
        let ((r0, r1), (z0, z1)) = bounds(all);
        let mut c = ChartBuilder::on(&right)
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(65)
            .caption(labels.profile_caption, ("sans-serif", 20))
            .build_cartesian_2d(r0.min(0.0)..r1, z0..z1)
            .map_err(e)?;
        c.configure_mesh().x_desc(labels.profile_x).y_desc(labels.profile_y).draw().map_err(e)?;
        for (k, p) in profiles.iter().enumerate() {
            let col = PALETTE[k % PALETTE.len()];
            c.draw_series(LineSeries::new(p.points.iter().copied(), col.stroke_width(2)))
                .map_err(e)?
                .label((labels.legend)(p.depth))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
            if let Some(a) = probe_radius {
                c.draw_series(LineSeries::new([(0.0, p.depth), (a, p.depth)], BLACK.stroke_width(3))).map_err(e)?;
            }
        }
        c.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw().map_err(e)?;
        Ok(())
    })
}

/// Force–depth curve (left) and deformed profiles (right).
pub fn indentation_figure(
    path: &Path,
    overwrite: bool,
    title: &str,
    curve: &[(f64, f64)],
    profiles: &[ProfileCurve],
    probe_radius: f64,
) -> Result<(), PlotError> {
    let labels = Labels {
        curve_caption: "probe force",
        curve_x: "probe displacement d (mm)",
        curve_y: "force (N)",
        profile_caption: "deformed membrane (meridian)",
        profile_x: "r (mm)",
        profile_y: "z (mm, into the membrane)",
        legend: |d| format!("d = {d:.1} mm"),
    };
    curve_and_profiles(path, overwrite, title, &labels, curve, profiles, Some(probe_radius))
}

/// Data, points used and fitted curve (top), residuals (bottom).
pub fn fit_figure(path: &Path, overwrite: bool, fig: &FitFigure) -> Result<(), PlotError> {
    draw_png(path, overwrite, (1000, 800), |root| {
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        let root = root.titled(&fig.title, ("sans-serif", 22)).map_err(e)?;
        let (top, bottom) = root.split_vertically(520);
        let ((x0, x1), (y0, y1)) = bounds(fig.data.iter().chain(fig.model).copied());
        let mut c = chart(&top, x0..x1, y0..y1)?;
        c.configure_mesh().x_desc("probe displacement d (mm)").y_desc("force (N)").draw().map_err(e)?;
        c.draw_series(fig.data.iter().map(|&p| Circle::new(p, 2, RGBColor(120, 120, 120).filled())))
            .map_err(e)?
            .label("recording")
            .legend(|(x, y)| Circle::new((x + 10, y), 2, RGBColor(120, 120, 120).filled()));
        c.draw_series(fig.used.iter().map(|&p| Circle::new(p, 5, PALETTE[0].stroke_width(2))))
            .map_err(e)?
            .label("points used")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, PALETTE[0].stroke_width(2)));
        c.draw_series(LineSeries::new(fig.model.iter().copied(), PALETTE[1].stroke_width(2)))
            .map_err(e)?
            .label("fitted model")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], PALETTE[1].stroke_width(2)));
        legend(&mut c, SeriesLabelPosition::UpperLeft)?;

        let rmax = fig.residuals.iter().map(|p| p.1.abs()).fold(0.0, f64::max).max(1e-9) * 1.15;
        let mut c = residual_chart(&bottom, x0..x1, rmax, "probe displacement d (mm)", "residual (N)")?;
        c.draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], BLACK)).map_err(e)?;
        c.draw_series(fig.residuals.iter().map(|&p| Circle::new(p, 3, PALETTE[0].filled()))).map_err(e)?;
        Ok(())
    })
}

/// Force–approach curve (left) and deformed capsule meridians (right), like
/// Liu et al.'s Figures 8–10.
pub fn compression_figure(
    path: &Path,
    overwrite: bool,
    title: &str,
    curve: &[(f64, f64)],
    profiles: &[ProfileCurve],
) -> Result<(), PlotError> {
    let labels = Labels {
        curve_caption: "plate force",
        curve_x: "approach α",
        curve_y: "F / (μ r0)",
        profile_caption: "deformed meridian (upper half)",
        profile_x: "ρ / r0",
        profile_y: "η / r0",
        legend: |a| format!("α = {a:.2}"),
    };
    curve_and_profiles(path, overwrite, title, &labels, curve, profiles, None)
}

/// A closed 2-D shape (e.g. a capsule's section in the shear plane) beside
/// the undeformed unit circle.
pub fn shape_figure(path: &Path, overwrite: bool, title: &str, points: &[(f64, f64)]) -> Result<(), PlotError> {
    draw_png(path, overwrite, (700, 700), |root| {
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        let root = root.titled(title, ("sans-serif", 18)).map_err(e)?;
        let m = points.iter().map(|p| p.0.abs().max(p.1.abs())).fold(1.0, f64::max) * 1.1;
        let mut c = ChartBuilder::on(&root)
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(-m..m, -m..m)
            .map_err(e)?;
        c.configure_mesh().x_desc("x1 (flow)").y_desc("x2 (gradient)").draw().map_err(e)?;
        let circle: Vec<(f64, f64)> = (0..=360).map(|i| (i as f64).to_radians()).map(|t| (t.cos(), t.sin())).collect();
        c.draw_series(LineSeries::new(circle, RGBColor(150, 150, 150))).map_err(e)?;
        c.draw_series(LineSeries::new(points.iter().copied(), PALETTE[1].stroke_width(2))).map_err(e)?;
        Ok(())
    })
}

/// A mismatch diagnosis: force against (cumulative) time with the baseline
/// and the extended model, and residuals before and after, with the located
/// mismatch regions shaded (`keyhole diagnose --plot`).
pub struct DiagnosisFigure<'a> {
    pub title: String,
    /// `(t, force)` of the recording(s), time cumulative over recordings.
    pub data: &'a [(f64, f64)],
    /// Model curves, one segment per recording.
    pub baseline: &'a [Vec<(f64, f64)>],
    pub extended: &'a [Vec<(f64, f64)>],
    pub extended_label: String,
    /// `(t, data − model)` before and after.
    pub residual_before: &'a [(f64, f64)],
    pub residual_after: &'a [(f64, f64)],
    /// Time spans of the located regions.
    pub regions: &'a [(f64, f64)],
}

pub fn diagnosis_figure(path: &Path, overwrite: bool, fig: &DiagnosisFigure) -> Result<(), PlotError> {
    draw_png(path, overwrite, (1100, 900), |root| {
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        let root = root.titled(&fig.title, ("sans-serif", 20)).map_err(e)?;
        let (top, bottom) = root.split_vertically(500);
        let ((x0, x1), (y0, y1)) =
            bounds(fig.data.iter().chain(fig.baseline.iter().flatten()).chain(fig.extended.iter().flatten()).copied());
        let shade = RGBColor(255, 200, 120).mix(0.35);
        let mut c = chart(&top, x0..x1, y0..y1)?;
        c.configure_mesh().x_desc("time (s)").y_desc("force (N)").draw().map_err(e)?;
        c.draw_series(fig.regions.iter().map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], shade.filled())))
            .map_err(e)?;
        c.draw_series(fig.data.iter().map(|&p| Circle::new(p, 1, RGBColor(120, 120, 120).filled())))
            .map_err(e)?
            .label("recording")
            .legend(|(x, y)| Circle::new((x + 10, y), 2, RGBColor(120, 120, 120).filled()));
        for (k, (segments, label)) in
            [(fig.baseline, "baseline (elastic + offset)".to_string()), (fig.extended, fig.extended_label.clone())]
                .into_iter()
                .enumerate()
        {
            let style = PALETTE[k].stroke_width(2);
            for (i, seg) in segments.iter().enumerate() {
                let drawn = c.draw_series(LineSeries::new(seg.iter().copied(), style)).map_err(e)?;
                if i == 0 {
                    drawn.label(label.clone()).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
        }
        legend(&mut c, SeriesLabelPosition::UpperRight)?;

        let rmax = fig
            .residual_before
            .iter()
            .chain(fig.residual_after)
            .map(|p| p.1.abs())
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            .max(1e-9)
            * 1.1;
        let mut c = residual_chart(&bottom, x0..x1, rmax, "time (s)", "data − model (N)")?;
        c.draw_series(fig.regions.iter().map(|&(a, b)| Rectangle::new([(a, -rmax), (b, rmax)], shade.filled())))
            .map_err(e)?
            .label("located mismatch")
            .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], shade.filled()));
        c.draw_series(fig.residual_before.iter().map(|&p| Circle::new(p, 1, PALETTE[0].filled())))
            .map_err(e)?
            .label("before (baseline)")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, PALETTE[0].filled()));
        c.draw_series(fig.residual_after.iter().map(|&p| Circle::new(p, 1, PALETTE[1].filled())))
            .map_err(e)?
            .label("after (extended)")
            .legend(|(x, y)| Circle::new((x + 10, y), 3, PALETTE[1].filled()));
        legend(&mut c, SeriesLabelPosition::UpperRight)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn figures_drawn_at_once_in_one_directory_do_not_collide() {
        let dir = tempfile::tempdir().unwrap();
        let points: Vec<(f64, f64)> =
            (0..=64).map(|i| i as f64 / 64.0 * std::f64::consts::TAU).map(|t| (1.2 * t.cos(), 0.8 * t.sin())).collect();
        std::thread::scope(|s| {
            for k in 0..4 {
                let (path, points) = (dir.path().join(format!("shape{k}.png")), &points);
                s.spawn(move || shape_figure(&path, false, &format!("shape {k}"), points).unwrap());
            }
        });
        let mut names: Vec<String> =
            std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        names.sort();
        assert_eq!(names, ["shape0.png", "shape1.png", "shape2.png", "shape3.png"]);
        for name in &names {
            assert!(std::fs::read(dir.path().join(name)).unwrap().starts_with(b"\x89PNG"), "{name}");
        }
        let again = shape_figure(&dir.path().join("shape0.png"), false, "again", &points);
        assert!(matches!(again, Err(PlotError::WouldOverwrite { .. })));
        shape_figure(&dir.path().join("shape0.png"), true, "again", &points).unwrap();
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);
    }
}
