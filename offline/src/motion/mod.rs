//! Parametric control and transitions (paper sections IV, V-B, V-C).
//!
//! [`alignment`] finds cycles and time-aligns sources (DTW, phase tables); [`blend`] is the
//! nonlinear mesh blend and [`blend_table`] stores its corrections for the runtime's hybrid
//! blend; [`parameter_map`] maps blend weights to a parameter such as speed ([`ground_speed`]
//! measures it for clips that play in place); [`space`] prepares a parametric space;
//! [`pose_distance`] and [`transitions`] find transition points; [`seamless`] edits transition
//! targets in space-time. [`spec`] is the `[[space]]`/`[transitions]` manifest schema, [`stage`]
//! builds those sections, and [`script`] reads the control scripts `surfpack play` runs.

pub mod alignment;
pub mod blend;
pub mod blend_table;
pub mod ground_speed;
pub mod parameter_map;
pub mod pose_distance;
pub mod script;
pub mod seamless;
pub mod space;
pub mod spec;
pub mod stage;
pub mod transitions;
