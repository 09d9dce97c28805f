//! The trainee's overlay: what stays on the laparoscopic image while the
//! drawers are shut — a tip-force gauge per instrument, the exercise timer,
//! warnings (too much force, an over-stressed capsule, physics behind real
//! time or stopped) and a one-line status (optics, frame time, render
//! scale, which keys open the drawers). Small, translucent and at the
//! image's top edge, so that the view stays the trainee's.

use crate::sim::controls::Optics;
use crate::sim::instrument::InstrumentRole;
use crate::sim::metrics::{ForceBand, Thresholds};
use crate::sim::runtime::Snapshot;

/// What the status line shows.
pub struct Status {
    pub active: InstrumentRole,
    pub optics: Optics,
    /// The last frame's interval (ms).
    pub frame_ms: f64,
    /// The internal render scale and the frame-rate cap of the frame budget.
    pub render_scale: f32,
    pub frame_rate_cap: f64,
    pub scripted: bool,
}

const WARNING: egui::Color32 = egui::Color32::from_rgb(235, 70, 50);

/// Draws the overlay at the top of the screen.
pub fn show(ctx: &egui::Context, s: &Snapshot, status: &Status) {
    let frame = egui::Frame::new()
        .fill(egui::Color32::from_black_alpha(150))
        .corner_radius(6.0)
        .inner_margin(egui::Margin::same(8));
    egui::Area::new(egui::Id::unique("trainee overlay"))
        .anchor(egui::Align2::CENTER_TOP, egui::vec2(0.0, 8.0))
        .interactable(false)
        .show(ctx, |ui| {
            frame.show(ui, |ui| {
                ui.set_max_width(520.0);
                let t = s.metrics.thresholds;
                ui.horizontal(|ui| {
                    for role in InstrumentRole::ALL {
                        let i = &s.instruments[role];
                        let name = match role {
                            InstrumentRole::Grasper if i.held > 0 => format!("grasper · {} held", i.held),
                            _ => role.name().to_string(),
                        };
                        gauge(ui, &name, i.force.length(), &t, status.active == role);
                    }
                    ui.label(egui::RichText::new(timer(s.metrics.elapsed_s)).monospace().size(18.0));
                });
                for w in warnings(s) {
                    ui.colored_label(WARNING, w);
                }
                ui.small(format!(
                    "optics {} · frame {:.0} ms · render {:.0} %{} · {}C clinician · M trainee · H help",
                    if status.optics == Optics::Zero { "0°" } else { "30°" },
                    status.frame_ms,
                    100.0 * status.render_scale,
                    if status.frame_rate_cap < 60.0 {
                        format!(" at ≤ {:.0} Hz", status.frame_rate_cap)
                    } else {
                        String::new()
                    },
                    if status.scripted { "scripted · " } else { "" },
                ));
            });
        });
}

/// `m:ss` of the exercise clock.
fn timer(seconds: f64) -> String {
    let s = seconds.max(0.0) as u64;
    format!("{}:{:02}", s / 60, s % 60)
}

/// The warnings a snapshot calls for, most urgent first.
pub fn warnings(s: &Snapshot) -> Vec<String> {
    let mut out = vec![];
    if let Some(e) = &s.error {
        out.push(format!("physics stopped: {e}"));
    }
    let t = s.metrics.thresholds;
    for role in InstrumentRole::ALL {
        let f = s.instruments[role].force.length();
        if t.band(f) == ForceBand::Danger {
            out.push(format!("too much force on the {}: {f:.1} N (limit {:.1} N)", role.name(), t.limit_n));
        }
    }
    if let Some(r) = s.tension_ratio.iter().copied().reduce(f32::max).filter(|&r| r >= 1.0) {
        out.push(format!("capsule over-stressed: {:.0} % of its damage tension", 100.0 * r));
    }
    if s.behind_real_time && s.error.is_none() && !s.paused {
        out.push(format!("physics behind real time: {:.2}×", s.real_time_factor));
    }
    if s.step_lengthened() && s.error.is_none() && !s.paused {
        out.push(format!(
            "physics step lengthened to {:.0} ms to keep real time (configured {:.0} ms)",
            s.dt * 1e3,
            s.configured_dt * 1e3
        ));
    }
    if s.paused {
        out.push("paused (P)".into());
    }
    out
}

/// A tip-force gauge coloured by band.
fn gauge(ui: &mut egui::Ui, name: &str, force: f64, t: &Thresholds, active: bool) {
    let colour = match t.band(force) {
        ForceBand::Safe => egui::Color32::from_rgb(60, 170, 80),
        ForceBand::Caution => egui::Color32::from_rgb(230, 180, 40),
        ForceBand::Danger => egui::Color32::from_rgb(220, 50, 40),
    };
    let label = format!("{}{name} {force:.2} N", if active { "▶ " } else { "" });
    let full_scale = 1.5 * t.limit_n.max(1e-3);
    ui.add(
        egui::ProgressBar::new((force / full_scale).clamp(0.0, 1.0) as f32)
            .fill(colour)
            .desired_width(190.0)
            .text(label),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timer_reads_minutes_and_seconds() {
        assert_eq!(timer(0.0), "0:00");
        assert_eq!(timer(75.9), "1:15");
        assert_eq!(timer(-3.0), "0:00");
    }
}
