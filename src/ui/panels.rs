//! The drawers that open over the laparoscopic image: the trainee's (force
//! plots, exercise metrics and their export; key M) and the clinician's
//! (tissue presets, live law edits, save-as-new, the preset's curve, and
//! "Load organ…"; key C), the help window (H), and the overlay that stays
//! when they are shut ([`super::overlay`]). Everything is drawn over the
//! image, which always fills the window.

use super::organ_form::{OrganForm, OrganRequest};
use super::overlay::{self, Status};
use crate::io::preset::bundled::{self, Parameter};
use crate::io::preset::Preset;
use crate::render::scene::Layout;
use crate::sim::instrument::InstrumentRole;
use crate::sim::runtime::{Command, Snapshot};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use std::collections::VecDeque;
use std::path::PathBuf;

/// Seconds of force history in the force–time plot.
const HISTORY_S: f64 = 10.0;
/// Most points kept in the force–depth trace.
const TRACE_POINTS: usize = 20_000;

/// Files to export the exercise to: `STEM.csv`, `STEM.json` and the probe
/// trace as `STEM.recording.csv`.
pub struct Export {
    pub stem: String,
    pub overwrite: bool,
}

impl Export {
    /// Writes the metrics and the probe's force–depth trace (in the shared
    /// recording format; the "clamp" radius is the hilum attachment's).
    pub fn write(&self, exercise: &crate::sim::metrics::Exercise, probe_radius: f64, support_radius: f64) -> String {
        let (csv, json, rec) = (
            PathBuf::from(format!("{}.csv", self.stem)),
            PathBuf::from(format!("{}.json", self.stem)),
            PathBuf::from(format!("{}.recording.csv", self.stem)),
        );
        if let Err(e) = exercise.report().write(Some(&csv), Some(&json), self.overwrite) {
            return e.to_string();
        }
        match exercise.probe_trace().write_recording(&rec, probe_radius, support_radius, self.overwrite) {
            Ok(()) => format!("wrote {}, {} and {}", csv.display(), json.display(), rec.display()),
            Err(e) => format!("wrote {} and {}; probe trace: {e}", csv.display(), json.display()),
        }
    }
}

/// The preset's indentation curve and its source recording (depth mm,
/// force N), for the preset they were computed for.
struct PresetCurve {
    preset: Preset,
    curve: Vec<[f64; 2]>,
    recording: Option<Vec<[f64; 2]>>,
}

pub struct Panels {
    pub tension_view: bool,
    pub help: bool,
    /// Which drawers are open.
    pub clinician_open: bool,
    pub trainee_open: bool,
    /// An organ the clinician asked for (the app loads it: it restarts the
    /// physics).
    pub organ_request: Option<OrganRequest>,
    organ_form: OrganForm,
    /// An export the trainee asked for (the app writes it: it needs the
    /// exercise from the physics thread).
    pub export: Option<Export>,
    /// The last outcome shown under the panels.
    pub message: String,
    commands: Vec<Command>,
    history: VecDeque<[f64; 3]>,
    depth_trace: Vec<[f64; 2]>,
    last_step: u64,
    // Clinician panel.
    preset_file: Option<PathBuf>,
    load_path: String,
    save_name: String,
    save_path: String,
    overwrite: bool,
    export_stem: String,
    curve: Option<PresetCurve>,
}

impl Panels {
    pub fn new(preset_file: Option<PathBuf>) -> Self {
        Self {
            tension_view: false,
            help: false,
            clinician_open: false,
            trainee_open: false,
            organ_request: None,
            organ_form: OrganForm::default(),
            export: None,
            commands: vec![],
            history: VecDeque::new(),
            depth_trace: vec![],
            last_step: 0,
            preset_file,
            load_path: String::new(),
            save_name: "my-spleen".into(),
            save_path: "my-spleen.toml".into(),
            overwrite: false,
            export_stem: "exercise".into(),
            message: String::new(),
            curve: None,
        }
    }

    /// Clears the force history and traces (a new organ, a new scene).
    pub fn forget_history(&mut self) {
        self.history.clear();
        self.depth_trace.clear();
        self.last_step = 0;
        self.curve = None;
    }

    pub fn take_commands(&mut self) -> Vec<Command> {
        std::mem::take(&mut self.commands)
    }

    /// Takes in the latest snapshot (once per physics step seen).
    pub fn record(&mut self, s: &Snapshot, layout: &Layout) {
        if s.step == self.last_step {
            return;
        }
        self.last_step = s.step;
        let f = s.instruments.map(|i| i.force.length());
        let (probe, grasper) = (InstrumentRole::Probe, InstrumentRole::Grasper);
        self.history.push_back([s.time, f[probe], f[grasper]]);
        while self.history.front().is_some_and(|h| h[0] < s.time - HISTORY_S) {
            self.history.pop_front();
        }
        self.depth_trace.push([layout.probe_depth(&s.instruments[probe].pose), f[probe]]);
        if self.depth_trace.len() > TRACE_POINTS {
            self.depth_trace.drain(..TRACE_POINTS / 2);
        }
    }

    /// Draws the overlay and the open drawers over the image.
    pub fn show(&mut self, ui: &mut egui::Ui, s: &Snapshot, status: &Status) {
        let ctx = &ui.ctx().clone();
        overlay::show(ctx, s, status);
        let frame = egui::Frame::side_top_panel(&ctx.global_style()).fill(egui::Color32::from_black_alpha(215));
        if self.trainee_open {
            egui::Panel::right("trainee").frame(frame).default_size(340.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.trainee(ui, s));
            });
        }
        if self.clinician_open {
            egui::Panel::left("clinician").frame(frame).default_size(300.0).show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| self.clinician(ui, s));
            });
        }
        let drawer_open = self.trainee_open || self.clinician_open;
        if !self.message.is_empty() && !drawer_open {
            egui::Area::new(egui::Id::unique("message"))
                .anchor(egui::Align2::LEFT_BOTTOM, egui::vec2(8.0, -8.0))
                .interactable(false)
                .show(ctx, |ui| {
                    egui::Frame::new().fill(egui::Color32::from_black_alpha(150)).inner_margin(6).show(ui, |ui| {
                        ui.label(&self.message);
                    });
                });
        }
        if self.help {
            egui::Window::new("Controls").collapsible(false).show(ctx, |ui| {
                egui::Grid::new("help").striped(true).show(ui, |ui| {
                    for (keys, what) in crate::sim::controls::help_lines() {
                        ui.monospace(keys);
                        ui.label(what);
                        ui.end_row();
                    }
                });
            });
        }
    }

    fn trainee(&mut self, ui: &mut egui::Ui, s: &Snapshot) {
        let t = s.metrics.thresholds;
        ui.heading("Physics");
        ui.label(format!(
            "physics {:.2}× real time, time step {:.0} ms, last step took {:.1} ms",
            s.real_time_factor,
            s.dt * 1e3,
            s.step_ms
        ));
        ui.separator();
        ui.label("Tip force against time (N)");
        let probe: Vec<[f64; 2]> = self.history.iter().map(|h| [h[0], h[1]]).collect();
        let grasper: Vec<[f64; 2]> = self.history.iter().map(|h| [h[0], h[2]]).collect();
        Plot::new("force_time").height(130.0).include_y(0.0).include_y(t.limit_n).legend(Legend::default()).show(
            ui,
            |p| {
                p.line(Line::new("probe", PlotPoints::new(probe)));
                p.line(Line::new("grasper", PlotPoints::new(grasper)));
            },
        );
        ui.label("Probe force against depth (N vs mm past the top)");
        Plot::new("force_depth").height(130.0).include_y(0.0).show(ui, |p| {
            p.points(Points::new("probe", PlotPoints::new(self.depth_trace.clone())).radius(1.0));
        });
        ui.separator();
        ui.heading("Exercise");
        let m = &s.metrics;
        egui::Grid::new("metrics").striped(true).show(ui, |ui| {
            ui.label("elapsed");
            ui.label(format!("{:.1} s", m.elapsed_s));
            ui.end_row();
            for i in &m.instruments {
                ui.label(format!("{} path", i.name));
                let economy = i.economy_of_motion.map(|e| format!(" (economy {e:.2})")).unwrap_or_default();
                ui.label(format!("{:.0} mm{economy}", i.path_length_mm));
                ui.end_row();
                ui.label(format!("{} max force", i.name));
                ui.label(format!("{:.2} N, {:.1} s above {:.1} N", i.max_force_n, i.time_above_limit_s, t.limit_n));
                ui.end_row();
            }
            ui.label("capsule over-stress");
            ui.label(format!(
                "{} events, {:.1} s (peak {:.2})",
                m.over_stress_events, m.over_stress_time_s, m.peak_tension_ratio
            ));
            ui.end_row();
        });
        ui.horizontal(|ui| {
            ui.label("export as");
            ui.text_edit_singleline(&mut self.export_stem);
        });
        ui.checkbox(&mut self.overwrite, "overwrite existing files");
        if ui.button("Export metrics (.csv, .json) and probe trace (.recording.csv)").clicked() {
            let stem = self.export_stem.trim();
            if stem.is_empty() {
                self.message = "name the export first".into();
            } else {
                self.export = Some(Export { stem: stem.into(), overwrite: self.overwrite });
            }
        }
        ui.horizontal(|ui| {
            if ui.button("New exercise").clicked() {
                self.commands.push(Command::RestartExercise);
                self.history.clear();
                self.depth_trace.clear();
            }
            ui.checkbox(&mut self.tension_view, "tension colours (T)");
            ui.checkbox(&mut self.help, "help (H)");
        });
        if !self.message.is_empty() {
            ui.label(&self.message);
        }
    }

    fn clinician(&mut self, ui: &mut egui::Ui, s: &Snapshot) {
        if let Some(r) = self.organ_form.show(ui, &mut self.message) {
            self.organ_request = Some(r);
        }
        if !self.message.is_empty() {
            ui.label(&self.message);
        }
        ui.separator();
        let preset = &s.preset;
        ui.heading("Tissue preset");
        ui.label(format!("current: {} ({})", preset.name, preset.capsule.law));
        ui.horizontal_wrapped(|ui| {
            for name in bundled::bundled_names() {
                if ui.selectable_label(preset.name == name, name).clicked() {
                    match bundled::bundled(name) {
                        Ok(p) => {
                            self.preset_file = None;
                            self.commands.push(Command::SetPreset(Box::new(p)));
                        }
                        Err(e) => self.message = e.to_string(),
                    }
                }
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.load_path).hint_text("preset.toml").desired_width(170.0));
            if ui.button("Load").clicked() {
                let path = PathBuf::from(self.load_path.trim());
                match bundled::load(&path) {
                    Ok(p) => {
                        self.message = format!("loaded {}", p.name);
                        self.preset_file = Some(path);
                        self.commands.push(Command::SetPreset(Box::new(p)));
                    }
                    Err(e) => self.message = e.to_string(),
                }
            }
        });
        ui.separator();
        ui.label("Live edits (take effect at once)");
        let law = preset.capsule.law;
        for p in Parameter::ALL.into_iter().filter(|p| p.applies_to(law)) {
            let Some(mut v) = bundled::value(preset, p) else { continue };
            let (lo, hi) = p.range(law);
            let log = lo > 0.0 && hi / lo > 100.0;
            let label = p.key(law);
            if ui.add(egui::Slider::new(&mut v, lo..=hi).logarithmic(log).text(label)).changed() {
                self.commands.push(Command::SetParameter { parameter: p, value: v });
            }
        }
        let mut damage = s.damage_tension;
        let (lo, hi) = crate::io::preset::DAMAGE_TENSION_RANGE;
        if ui.add(egui::Slider::new(&mut damage, lo..=hi).logarithmic(true).text("damage tension N/mm")).changed() {
            self.commands.push(Command::SetDamageTension(damage));
        }
        // Where the value comes from, and the way back to the preset's (on
        // its own line: the panel keeps its width).
        if preset.capsule.damage_tension.is_some() {
            if ui.small_button("damage tension: use the preset's").clicked() {
                self.commands.push(Command::UsePresetDamageTension);
            }
        } else {
            ui.small("damage tension derived from the law");
        }
        ui.separator();
        ui.label("Save as a new preset");
        ui.horizontal(|ui| {
            ui.label("name");
            ui.text_edit_singleline(&mut self.save_name);
        });
        ui.horizontal(|ui| {
            ui.label("file");
            ui.text_edit_singleline(&mut self.save_path);
        });
        if ui.button("Save").clicked() {
            let path = PathBuf::from(self.save_path.trim());
            self.message = match bundled::save_as(preset, self.save_name.trim(), &path, self.overwrite) {
                Ok(_) => format!("saved {}", path.display()),
                Err(e) => e.to_string(),
            };
        }
        ui.separator();
        self.curve_plot(ui, preset);
    }

    /// The preset's indentation force curve on its rig beside the recording
    /// it was fitted to (recomputed only when the preset changes).
    fn curve_plot(&mut self, ui: &mut egui::Ui, preset: &Preset) {
        if self.curve.as_ref().is_none_or(|c| &c.preset != preset) {
            let curve = bundled::indentation_curve(preset, bundled::SEED_MAX_DEPTH_MM, 24)
                .map(|c| c.depth_mm.iter().zip(&c.force_n).map(|(d, f)| [*d, *f]).collect())
                .unwrap_or_default();
            let recording = bundled::source_recording(preset, self.preset_file.as_deref())
                .ok()
                .flatten()
                .map(|r| r.displacement_mm.iter().zip(&r.force_n).map(|(d, f)| [*d, *f]).collect());
            self.curve = Some(PresetCurve { preset: preset.clone(), curve, recording });
        }
        let Some(PresetCurve { curve, recording, .. }) = &self.curve else { return };
        ui.label(format!(
            "Indentation force (N) vs depth (mm){}",
            if recording.is_some() { ": preset and its recording" } else { ": preset (no source recording found)" }
        ));
        let (curve, recording) = (curve.clone(), recording.clone());
        Plot::new("preset_curve").height(150.0).include_y(0.0).legend(Legend::default()).show(ui, |p| {
            p.line(Line::new("preset", PlotPoints::new(curve)));
            if let Some(r) = recording {
                p.points(Points::new("recording", PlotPoints::new(r)).radius(1.5));
            }
        });
    }
}
