//! Control scripts for the player: the runtime's script dialect ([`surfpack_runtime::script`],
//! the same one `surfpack play` reads; docs/SCRIPTS.md) turned into player [`Input`]s.
//!
//! ```text
//! # seconds  event
//! 0.0  play locomotion  # start a motion afresh
//! 0.5  key Space        # any key name the player knows (input::Key::parse)
//! 2.0  clip run         # play the clip called "run"
//! 2.5  orbit 30 -10     # turn the camera: yaw and pitch in degrees
//! 3.0  zoom 2           # wheel notches, positive is closer
//! 3.5  goto jump        # go to a motion (space or clip): a transition under the controller
//! 4.0  param 2.5        # request the first parameter of the space playing ...
//! 4.5  param speed 1.6  # ... or a parameter by its name
//! 5.0  rate 0.5         # playback speed
//! 9.0  end              # the script's length (`--loop` starts it again here)
//! ```

use crate::app::axis_named;
use crate::input::{Input, Key};
use std::fmt;
use std::path::Path;
use surfpack_runtime::script::{self, ScriptEvent};
use surfpack_runtime::Pack;

/// One event of a script.
#[derive(Debug, Clone, PartialEq)]
pub struct TimedInput {
    /// Seconds from the start.
    pub time: f64,
    pub input: Input,
    /// 1-based line number in the script, for messages.
    pub line: usize,
}

/// A parsed script, events in time order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Script {
    pub events: Vec<TimedInput>,
    /// The time of its `end` line, if it has one.
    pub end: Option<f64>,
}

/// What is wrong with a script, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptError {
    /// 1-based line number.
    pub line: usize,
    pub message: String,
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for ScriptError {}

impl Script {
    /// Parses script text.
    pub fn parse(text: &str) -> Result<Script, ScriptError> {
        let mut out = Script::default();
        for parsed in script::parse(text) {
            let l = parsed.map_err(|e| ScriptError {
                line: e.line,
                message: e.kind.to_string(),
            })?;
            let input = match l.event {
                ScriptEvent::Play(name) => Input::Play(name.to_string()),
                ScriptEvent::Goto(name) => Input::Goto(name.to_string()),
                ScriptEvent::Clip(name) => Input::Clip(name.to_string()),
                ScriptEvent::Param { name, value } => Input::Param {
                    name: name.map(str::to_string),
                    value,
                },
                ScriptEvent::Rate(rate) => Input::Rate(rate),
                ScriptEvent::Key(name) => Input::Key(Key::parse(name).ok_or_else(|| ScriptError {
                    line: l.line,
                    message: format!(
                        "unknown key '{name}' (known: Space Left Right Up Down Tab 0-9 H ? I W G R Escape Q)"
                    ),
                })?),
                ScriptEvent::Orbit { yaw, pitch } => Input::Orbit { yaw, pitch },
                ScriptEvent::Zoom(notches) => Input::Zoom(notches),
                ScriptEvent::End => {
                    out.end = Some(l.time);
                    continue;
                }
            };
            out.events.push(TimedInput {
                time: l.time,
                input,
                line: l.line,
            });
        }
        Ok(out)
    }

    /// How long one pass of the script lasts: its `end` time, else its last event's time.
    pub fn length(&self) -> f64 {
        self.end.or(self.events.last().map(|e| e.time)).unwrap_or(0.0)
    }

    /// Reads and parses a script file; errors name the file and line.
    pub fn load(path: &Path) -> anyhow::Result<Script> {
        let text =
            std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("cannot read script {}: {e}", path.display()))?;
        Script::parse(&text).map_err(|e| anyhow::anyhow!("{}:{}: {}", path.display(), e.line, e.message))
    }

    /// Checks the names the script uses against `pack`: every `clip` is a clip, every `goto` a
    /// motion, every `param` an axis of a space (and a `param` needs a space at all).
    pub fn check(&self, pack: &Pack<'_>) -> Result<(), ScriptError> {
        for event in &self.events {
            let fail = |message: String| {
                Err(ScriptError {
                    line: event.line,
                    message,
                })
            };
            match &event.input {
                Input::Clip(name) if pack.find_clip(name).is_none() => {
                    let names: Vec<&str> = (0..pack.clip_count())
                        .filter_map(|c| pack.clip(c))
                        .map(|c| c.name())
                        .collect();
                    return fail(format!("the pack has no clip '{name}' (clips: {})", names.join(", ")));
                }
                Input::Goto(name) | Input::Play(name) if pack.find_motion(name).is_none() => {
                    let names: Vec<&str> = pack.motions().map(|m| pack.motion_name(m)).collect();
                    return fail(format!(
                        "the pack has no motion '{name}' (motions: {})",
                        names.join(", ")
                    ));
                }
                Input::Param { .. } if pack.space_count() == 0 => {
                    return fail("'param' needs a parametric space, and the pack has none".into());
                }
                Input::Param { name: Some(name), .. } if axis_named(pack, name).is_none() => {
                    let names: Vec<&str> = (0..pack.space_count())
                        .filter_map(|s| pack.space(s))
                        .flat_map(|s| (0..s.dimensions()).filter_map(move |a| s.parameter(a).map(|p| p.0)))
                        .collect();
                    return fail(format!(
                        "no space of the pack has a parameter '{name}' (parameters: {})",
                        names.join(", ")
                    ));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Hands out events in time order as a clock moves forward.
    pub fn cursor(&self) -> ScriptCursor<'_> {
        ScriptCursor { script: self, next: 0 }
    }
}

/// Position in a script while it plays.
pub struct ScriptCursor<'s> {
    script: &'s Script,
    next: usize,
}

impl<'s> ScriptCursor<'s> {
    /// The events due at or before `time` that were not handed out yet.
    pub fn due(&mut self, time: f64) -> &'s [TimedInput] {
        let start = self.next;
        let events = &self.script.events;
        while self.next < events.len() && events[self.next].time <= time + 1e-9 {
            self.next += 1;
        }
        &events[start..self.next]
    }

    pub fn finished(&self) -> bool {
        self.next >= self.script.events.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_every_event_kind() {
        let s =
            Script::parse("# demo\n\n0.5 key Space\n1.5 key Up # faster\n2 clip run\n2.5 orbit 30 -10\n3 zoom -1.5\n3.5 goto jump\n4 param 2.5\n4.5 param speed 1.6\n")
                .unwrap();
        let inputs: Vec<_> = s.events.iter().map(|e| (e.time, e.input.clone(), e.line)).collect();
        assert_eq!(
            inputs,
            vec![
                (0.5, Input::Key(Key::Space), 3),
                (1.5, Input::Key(Key::Up), 4),
                (2.0, Input::Clip("run".into()), 5),
                (
                    2.5,
                    Input::Orbit {
                        yaw: 30.0,
                        pitch: -10.0
                    },
                    6
                ),
                (3.0, Input::Zoom(-1.5), 7),
                (3.5, Input::Goto("jump".into()), 8),
                (4.0, Input::Param { name: None, value: 2.5 }, 9),
                (
                    4.5,
                    Input::Param {
                        name: Some("speed".into()),
                        value: 1.6
                    },
                    10
                ),
            ]
        );
    }

    #[test]
    fn player_errors_name_the_line() {
        // The dialect's own errors are tested in the runtime; these are the player's.
        let cases = [
            ("0 key Space\nabc key Up\n", 2, "not a time"),
            ("0 key F13\n", 1, "unknown key 'F13'"),
            ("# c\n0 jump\n", 2, "unknown event 'jump'"),
        ];
        for (text, line, needle) in cases {
            let e = Script::parse(text).expect_err(text);
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.message.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn play_rate_and_end_map_to_inputs_and_length() {
        let s = Script::parse("0 play idle\n1 rate 0.5\n2 goto jump\n").unwrap();
        assert_eq!(s.events[0].input, Input::Play("idle".into()));
        assert_eq!(s.events[1].input, Input::Rate(0.5));
        assert_eq!((s.end, s.length()), (None, 2.0));
        let s = Script::parse("0 play idle\n2 goto jump\n7.5 end\n").unwrap();
        assert_eq!((s.events.len(), s.end, s.length()), (2, Some(7.5), 7.5));
    }

    #[test]
    fn cursor_hands_out_each_event_once() {
        let s = Script::parse("0 key Up\n1 key Up\n1 key Down\n3 key Space\n").unwrap();
        let mut c = s.cursor();
        assert_eq!(c.due(0.0).len(), 1);
        assert_eq!(c.due(0.5).len(), 0);
        assert_eq!(c.due(2.0).len(), 2);
        assert!(!c.finished());
        assert_eq!(c.due(10.0).len(), 1);
        assert!(c.finished());
    }
}
