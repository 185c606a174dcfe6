//! Every control of the player in one place: the keys it knows, what each key does, and the
//! input events that scripts, recordings and the window all feed into the app.
//!
//! The same keys drive both kinds of pack: a pack with parametric spaces or transitions plays
//! through the runtime's motion controller (up/down set the parameter, number keys request
//! transitions), a pack of plain clips through a clip player (up/down set the rate, number keys
//! switch clips). What an [`Action`] means in each is decided in `app.rs`.

use serde::{Deserialize, Serialize};

/// A key the player reacts to, independent of the windowing library (scripts and recordings
/// name keys with these).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Key {
    Space,
    Left,
    Right,
    Up,
    Down,
    Tab,
    /// A digit key, 0..=9.
    Digit(u8),
    H,
    Question,
    W,
    G,
    R,
    Escape,
    Q,
    I,
}

/// What the player does in response to a key.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    TogglePause,
    /// Pause and move one frame forwards.
    StepForward,
    /// Pause and move one frame backwards.
    StepBack,
    /// Raise the parameter of the space playing by a tenth of its range (plain clips: the
    /// playback rate by 0.25).
    Increase,
    /// Lower the parameter, or the playback rate.
    Decrease,
    /// Go to motion `n` (0-based, in `Pack::graph_motions()` order: the spaces and clips the
    /// transitions join): a transition request under the controller, a clip switch in a pack of
    /// plain clips.
    SelectMotion(usize),
    /// Go to the next motion (under the controller: the next one a transition reaches).
    NextMotion,
    ToggleHelp,
    /// Show or hide the HUD (kiosks start without it: `--no-hud`).
    ToggleHud,
    ToggleWireframe,
    ToggleGround,
    ResetCamera,
    Quit,
}

/// An input event: what the window produces each frame, what script lines become, and what a
/// recording stores. New variants go at the end, so older recordings still decode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Input {
    Key(Key),
    /// Play the clip with this name (under the controller: request it, like [`Input::Goto`]).
    Clip(String),
    /// Turn the camera by degrees.
    Orbit {
        yaw: f32,
        pitch: f32,
    },
    /// Zoom by wheel notches (positive is closer).
    Zoom(f32),
    /// Go to the motion (space or clip) with this name.
    Goto(String),
    /// Request a parameter value: the axis called `name` (any space's), or with `None` the
    /// first axis of the space playing.
    Param {
        name: Option<String>,
        value: f32,
    },
    /// Start the motion with this name afresh (script `play`): a cut, not a transition.
    Play(String),
    /// Playback speed multiplier.
    Rate(f32),
}

/// The controls as shown by the help overlay: keys, then what they do.
pub const BINDINGS: &[(&str, &str)] = &[
    ("space", "pause / play"),
    ("left right", "step one frame"),
    ("up down", "parameter (clips: rate)"),
    ("1-9, tab", "go to motion / next"),
    ("mouse drag", "orbit camera"),
    ("wheel", "zoom"),
    ("w", "wireframe overlay"),
    ("g", "ground and shadow"),
    ("r", "reset camera"),
    ("h or ?", "this help"),
    ("i", "HUD on / off"),
    ("esc or q", "quit"),
];

/// The action a key triggers.
pub fn action_for(key: Key) -> Option<Action> {
    Some(match key {
        Key::Space => Action::TogglePause,
        Key::Right => Action::StepForward,
        Key::Left => Action::StepBack,
        Key::Up => Action::Increase,
        Key::Down => Action::Decrease,
        Key::Tab => Action::NextMotion,
        Key::Digit(0) => return None,
        Key::Digit(d) => Action::SelectMotion(d as usize - 1),
        Key::H | Key::Question => Action::ToggleHelp,
        Key::I => Action::ToggleHud,
        Key::W => Action::ToggleWireframe,
        Key::G => Action::ToggleGround,
        Key::R => Action::ResetCamera,
        Key::Escape | Key::Q => Action::Quit,
    })
}

impl Key {
    /// Parses a key name as written in scripts: `Space`, `Left`, `Up`, `Tab`, `3`, `H`, `?`
    /// (case-insensitive).
    pub fn parse(name: &str) -> Option<Key> {
        let lower = name.to_ascii_lowercase();
        Some(match lower.as_str() {
            "space" => Key::Space,
            "left" => Key::Left,
            "right" => Key::Right,
            "up" => Key::Up,
            "down" => Key::Down,
            "tab" => Key::Tab,
            "h" => Key::H,
            "i" => Key::I,
            "?" | "question" => Key::Question,
            "w" => Key::W,
            "g" => Key::G,
            "r" => Key::R,
            "escape" | "esc" => Key::Escape,
            "q" => Key::Q,
            d if d.len() == 1 && d.as_bytes()[0].is_ascii_digit() => Key::Digit(d.as_bytes()[0] - b'0'),
            _ => return None,
        })
    }

    /// Whether holding the key down repeats it (stepping and the parameter do; toggles do not).
    pub fn repeats(&self) -> bool {
        matches!(self, Key::Left | Key::Right | Key::Up | Key::Down)
    }

    /// The key of a minifb key code, if the player uses it. `?` is shift + slash.
    pub fn from_minifb(key: minifb::Key, shift: bool) -> Option<Key> {
        use minifb::Key as K;
        Some(match key {
            K::Space => Key::Space,
            K::Left => Key::Left,
            K::Right => Key::Right,
            K::Up => Key::Up,
            K::Down => Key::Down,
            K::Tab => Key::Tab,
            K::H => Key::H,
            K::I => Key::I,
            K::Slash if shift => Key::Question,
            K::W => Key::W,
            K::G => Key::G,
            K::R => Key::R,
            K::Escape => Key::Escape,
            K::Q => Key::Q,
            K::Key0 | K::NumPad0 => Key::Digit(0),
            K::Key1 | K::NumPad1 => Key::Digit(1),
            K::Key2 | K::NumPad2 => Key::Digit(2),
            K::Key3 | K::NumPad3 => Key::Digit(3),
            K::Key4 | K::NumPad4 => Key::Digit(4),
            K::Key5 | K::NumPad5 => Key::Digit(5),
            K::Key6 | K::NumPad6 => Key::Digit(6),
            K::Key7 | K::NumPad7 => Key::Digit(7),
            K::Key8 | K::NumPad8 => Key::Digit(8),
            K::Key9 | K::NumPad9 => Key::Digit(9),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_names_parse() {
        assert_eq!(Key::parse("Up"), Some(Key::Up));
        assert_eq!(Key::parse("space"), Some(Key::Space));
        assert_eq!(Key::parse("7"), Some(Key::Digit(7)));
        assert_eq!(Key::parse("?"), Some(Key::Question));
        assert_eq!(Key::parse("F13"), None);
        assert_eq!(Key::parse("12"), None);
    }

    #[test]
    fn number_keys_choose_motions_from_one() {
        assert_eq!(action_for(Key::Digit(1)), Some(Action::SelectMotion(0)));
        assert_eq!(action_for(Key::Digit(9)), Some(Action::SelectMotion(8)));
        assert_eq!(action_for(Key::Digit(0)), None);
        assert_eq!(action_for(Key::Question), action_for(Key::H));
    }
}
