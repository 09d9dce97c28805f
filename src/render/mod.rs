//! The wgpu renderer of the laparoscopic view (feature `gui`).
//!
//! Owns the GPU side of the simulator: adapter and device acquisition
//! ([`gpu`]), the frame's passes ([`renderer`]: the instruments' shadow map
//! ([`shadow`]) from the scope's spot light ([`light`]), the lit scene of
//! `shaders/scene.wgsl` with its procedural tissue texture, and the lens
//! pass ([`lens`]) that upscales a reduced internal resolution and adds the
//! scope's distortion and vignetting), offscreen rendering to an image for
//! `keyhole render` ([`readback`], [`offscreen`]), the camera ([`camera`]),
//! scene geometry ([`mesh`]), the default scene layout ([`scene`]) and the
//! run-time checks of the machine (a display, a runtime directory:
//! [`environment`]). The physics library never depends on this module.

pub mod camera;
pub mod environment;
pub mod gpu;
pub mod lens;
pub mod light;
pub mod mesh;
pub mod offscreen;
pub mod readback;
pub mod renderer;
pub mod scene;
pub mod shadow;

pub use gpu::{Gpu, RenderError};
pub use lens::Lens;
pub use light::ScopeLight;
pub use readback::{render_image, MAX_SIDE, OFFSCREEN_FORMAT};
pub use renderer::{DrawOptions, FrameGeometry, Renderer, Shading, MIN_RENDER_SCALE};
pub use shadow::SHADOW_MAP_SIZE;
