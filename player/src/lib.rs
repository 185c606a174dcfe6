//! surfpack-player: plays surfpack packs in a window or renders them to PNG frames.
//!
//! One file per concern: [`raster`] (software rasterizer), [`camera`] (orbit camera),
//! [`hud`] (bitmap-font overlay), [`input`] (every key binding), [`script`] (timed control
//! events), [`record`] (input recording and replay), [`headless`] (PNG frames and contact
//! sheet), [`window`] (minifb), [`app`] (the player state and its frame, over the runtime's
//! motion controller or clip player), [`demo`] (the demo pack), [`shapes`] (known meshes for
//! tests), [`kiosk`] (looping and attract-mode scripts, watching the pack file),
//! [`antialias`] (supersampled edges), [`surface`] (vertex colours and the base-colour texture).
#![forbid(unsafe_code)]

pub mod antialias;
pub mod app;
pub mod camera;
pub mod demo;
pub mod headless;
pub mod hud;
pub mod input;
pub mod kiosk;
pub mod raster;
pub mod record;
pub mod script;
pub mod shapes;
pub mod surface;
pub mod window;

pub use app::App;
