//! The interactive simulator (feature `gui`): a winit window filled by the
//! laparoscopic view through [`crate::render`], a trainee overlay on it
//! (force gauges, timer, warnings), drawers that open over it for the
//! trainee (force plots, metrics, export) and the clinician (tissue
//! presets, live law edits, save-as-new, "Load organ…"), the frame budget
//! that keeps the physics at real time ([`budget`]), the physics on its own
//! thread ([`crate::sim::runtime`]) and an optional gamepad ([`gamepad`],
//! gilrs).
//!
//! [`run`] opens the window; with [`AppOptions::frames`] it runs a scripted
//! instrument motion for that many frames, writes the metrics and exits —
//! what the window test and the README's frame-time figure use. With
//! [`AppOptions::live_input`] such a bounded run (frames or
//! [`AppOptions::seconds`]) takes the trainee's input instead of the script:
//! what the live-input window test drives with synthetic X events.

mod app;
pub mod budget;
pub mod exercise;
pub mod gamepad;
mod organ_form;
mod overlay;
mod panels;

pub use app::{run, AppError, AppOptions, BudgetShare, ControlsState, PoseState, RunSummary, SETTLED_WINDOW_S};
