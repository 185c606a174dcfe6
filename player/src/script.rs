//! Control scripts: timed input events, one per line.
//!
//! ```text
//! # seconds  event
//! 0.5  key Space        # any key name the player knows (input::Key::parse)
//! 1.0  key Space
//! 1.5  key Up
//! 2.0  clip run         # play the clip called "run"
//! 2.5  orbit 30 -10     # turn the camera: yaw and pitch in degrees
//! 3.0  zoom 2           # wheel notches, positive is closer
//! 3.5  goto jump        # go to a motion (space or clip): a transition under the controller
//! 4.0  param 2.5        # request the first parameter of the space playing ...
//! 4.5  param speed 1.6  # ... or a parameter by its name
//! ```
//!
//! Times are seconds from the start and must not decrease. `#` starts a comment.

use crate::app::axis_named;
use crate::input::{Input, Key};
use std::fmt;
use std::path::Path;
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
        let mut events = Vec::new();
        let mut last_time = 0.0f64;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let err = |message: String| ScriptError { line, message };
            let content = raw.split('#').next().unwrap_or("").trim();
            if content.is_empty() {
                continue;
            }
            let words: Vec<&str> = content.split_whitespace().collect();
            let time: f64 = words[0]
                .parse()
                .map_err(|_| err(format!("'{}' is not a time in seconds", words[0])))?;
            if !time.is_finite() || time < 0.0 {
                return Err(err(format!("time {time} must be a finite number of seconds >= 0")));
            }
            if time < last_time {
                return Err(err(format!("time {time} is before the previous event's {last_time}")));
            }
            last_time = time;
            let Some(&command) = words.get(1) else {
                return Err(err(
                    "missing event after the time (key, clip, goto, param, orbit or zoom)".into(),
                ));
            };
            let args = &words[2..];
            let want = |count: usize, usage: &str| {
                if args.len() == count {
                    Ok(())
                } else {
                    Err(err(format!("'{command}' takes {count} argument(s): {usage}")))
                }
            };
            let number = |s: &str| {
                s.parse::<f32>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| err(format!("'{s}' is not a number")))
            };
            let input = match command {
                "key" => {
                    want(1, "key NAME, e.g. key Up")?;
                    Input::Key(Key::parse(args[0]).ok_or_else(|| {
                        err(format!(
                            "unknown key '{}' (known: Space Left Right Up Down Tab 0-9 H ? W G R Escape Q)",
                            args[0]
                        ))
                    })?)
                }
                "clip" => {
                    want(1, "clip NAME")?;
                    Input::Clip(args[0].to_string())
                }
                "orbit" => {
                    want(2, "orbit YAW_DEGREES PITCH_DEGREES")?;
                    Input::Orbit {
                        yaw: number(args[0])?,
                        pitch: number(args[1])?,
                    }
                }
                "zoom" => {
                    want(1, "zoom NOTCHES")?;
                    Input::Zoom(number(args[0])?)
                }
                "goto" => {
                    want(1, "goto MOTION")?;
                    Input::Goto(args[0].to_string())
                }
                "param" => match args {
                    [value] => Input::Param {
                        name: None,
                        value: number(value)?,
                    },
                    [name, value] => Input::Param {
                        name: Some(name.to_string()),
                        value: number(value)?,
                    },
                    _ => return Err(err("'param' takes VALUE or NAME VALUE, e.g. param speed 2.5".into())),
                },
                other => {
                    return Err(err(format!(
                        "unknown event '{other}' (expected key, clip, goto, param, orbit or zoom)"
                    )))
                }
            };
            events.push(TimedInput { time, input, line });
        }
        Ok(Script { events })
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
                Input::Goto(name) if pack.find_motion(name).is_none() => {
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
    fn malformed_lines_report_their_line_number() {
        let cases = [
            ("0 key Space\nabc key Up\n", 2, "not a time"),
            ("1.0 key Space\n\n0.5 key Up\n", 3, "before the previous"),
            ("0 key F13\n", 1, "unknown key 'F13'"),
            ("0 key\n", 1, "takes 1 argument"),
            ("# c\n0 jump\n", 2, "unknown event 'jump'"),
            ("0 orbit 10\n", 1, "takes 2 argument"),
            ("0 zoom lots\n", 1, "'lots' is not a number"),
            ("\n\n\n-1 key Up\n", 4, ">= 0"),
            ("0 key Up\n2.0\n", 2, "missing event"),
            ("nan key Up\n", 1, "finite"),
            ("0 goto\n", 1, "'goto' takes 1 argument"),
            ("0 param\n", 1, "'param' takes VALUE or NAME VALUE"),
            ("0 param speed fast\n", 1, "'fast' is not a number"),
            ("0 param a b c\n", 1, "'param' takes"),
        ];
        for (text, line, needle) in cases {
            let e = Script::parse(text).expect_err(text);
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.message.contains(needle), "{text:?}: {e}");
        }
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
