//! Control scripts for the runtime's motion controller, for `surfpack play`, tests and
//! pipelines. The dialect is the runtime's ([`surfpack_runtime::script`], the one the player
//! reads too; docs/SCRIPTS.md):
//!
//! ```text
//! # time (s)  event
//! 0.0 play locomotion        # start a motion afresh (default: the pack's first motion)
//! 1.0 param speed 2.5        # set a parameter by its axis name (or `param 2.5`: the first axis)
//! 3.0 goto jump              # request a transition (`clip NAME` does the same)
//! 4.0 rate 0.5               # playback speed multiplier
//! 4.5 orbit 30 -10           # camera events (orbit, zoom) and `end` do not move the motion
//! ```
//!
//! `key` events press the interactive player's keys and are refused here: use the events above.

use crate::error::{Error, OrFail, Result};
use surfpack_runtime::script::{self, ScriptEvent};
use surfpack_runtime::{Controller, ControllerConfig, Event, Motion, Pack};

/// One command of a script that moves the motion.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Start a motion afresh (a cut): a new controller at the world origin.
    Play(String),
    /// Set a parameter: the axis with this name, or with `None` the first axis.
    Param(Option<String>, f32),
    /// Request a transition (script `goto` or `clip`).
    Goto(String),
    Rate(f32),
}

/// A command at a time, with the script line it came from (1-based).
#[derive(Debug, Clone, PartialEq)]
pub struct TimedCommand {
    pub line: usize,
    pub time: f64,
    pub command: Command,
}

/// Parses a script into the commands that move the motion (camera events and `end` are
/// skipped; `key` is refused).
pub fn parse_script(text: &str) -> Result<Vec<TimedCommand>> {
    let mut out = Vec::new();
    for parsed in script::parse(text) {
        let l = parsed.map_err(|e| Error::invalid(e.to_string()))?;
        let command = match l.event {
            ScriptEvent::Play(name) => Command::Play(name.to_string()),
            ScriptEvent::Goto(name) | ScriptEvent::Clip(name) => Command::Goto(name.to_string()),
            ScriptEvent::Param { name, value } => Command::Param(name.map(str::to_string), value),
            ScriptEvent::Rate(rate) => Command::Rate(rate),
            ScriptEvent::Key(key) => {
                return Err(Error::invalid(format!(
                    "line {}: 'key {key}' presses a key of the interactive player; here use play, \
                     goto, clip, param or rate",
                    l.line
                )))
            }
            ScriptEvent::Orbit { .. } | ScriptEvent::Zoom(_) | ScriptEvent::End => continue,
        };
        out.push(TimedCommand {
            line: l.line,
            time: l.time,
            command,
        });
    }
    Ok(out)
}

/// The parameter axis with `name` in any space of the pack.
fn axis_of(pack: &Pack<'_>, name: &str) -> Option<usize> {
    (0..pack.space_count()).find_map(|s| {
        let space = pack.space(s)?;
        (0..space.dimensions()).find(|&a| space.parameter(a).is_some_and(|(n, _, _)| n == name))
    })
}

/// An event of the controller, with the frame after which it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoggedEvent {
    pub frame: usize,
    pub event: Event,
}

/// Runs `script` on `pack` for `frames` frames at `fps`, calling `frame(index, positions,
/// controller)` with every world-space frame. Names in the script are checked against the pack
/// first (errors name the line). Returns the controller's events.
pub fn run_script(
    pack: &Pack<'_>,
    script: &[TimedCommand],
    fps: f32,
    frames: usize,
    config: ControllerConfig,
    mut frame: impl FnMut(usize, &[[f32; 3]], &Controller) -> Result<()>,
) -> Result<Vec<LoggedEvent>> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(Error::invalid(format!("fps = {fps} must be a positive number")));
    }
    let motion = |line: usize, name: &str| -> Result<Motion> {
        pack.find_motion(name).ok_or_else(|| {
            let names: Vec<&str> = pack.motions().map(|m| pack.motion_name(m)).collect();
            Error::invalid(format!(
                "line {line}: no motion named '{name}' in the pack (it has: {})",
                names.join(", ")
            ))
        })
    };
    // Check every name before playing anything.
    for c in script {
        match &c.command {
            Command::Play(n) | Command::Goto(n) => {
                motion(c.line, n)?;
            }
            Command::Param(Some(n), _) => {
                if axis_of(pack, n).is_none() {
                    return Err(Error::invalid(format!(
                        "line {}: no parameter named '{n}' in any space of the pack",
                        c.line
                    )));
                }
            }
            Command::Param(None, _) if pack.space_count() == 0 => {
                return Err(Error::invalid(format!(
                    "line {}: 'param' needs a parametric space, and the pack has none",
                    c.line
                )));
            }
            Command::Param(..) | Command::Rate(_) => {}
        }
    }
    // Like the player: the pack's first motion unless the script starts with `play` at time 0.
    let first = pack
        .graph_motions()
        .next()
        .or_else(|| pack.motions().next())
        .ok_or_else(|| Error::invalid(format!("pack '{}' has no motion to play", pack.name())))?;
    let start = |m: Motion| Controller::new(pack, m, config).or_fail(Error::invalid, "cannot start the controller");
    let mut controller = start(first)?;
    let mut parameter = controller.parameter_target();
    let n = pack.vertex_count();
    let (mut out, mut scratch) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(pack);
    let mut next = 0;
    let mut events = Vec::new();
    for f in 0..frames {
        let t = f as f64 / fps as f64;
        while next < script.len() && script[next].time <= t + 1e-9 {
            let c = &script[next];
            match &c.command {
                Command::Goto(name) => controller.request(pack, motion(c.line, name)?),
                Command::Param(name, v) => {
                    parameter[name.as_deref().and_then(|n| axis_of(pack, n)).unwrap_or(0)] = *v;
                    controller.set_parameter(parameter);
                }
                Command::Rate(r) => controller.set_rate(*r),
                Command::Play(name) => {
                    controller = start(motion(c.line, name)?)?;
                    parameter = controller.parameter_target();
                }
            }
            next += 1;
        }
        while let Some(event) = controller.poll_event() {
            events.push(LoggedEvent { frame: f, event });
        }
        controller
            .sample(pack, &mut out, &mut scratch, &mut decode.get())
            .map_err(|e| Error::invalid(format!("frame {f}: {e:?}")))?;
        frame(f, &out, &controller)?;
        controller.advance(pack, 1.0 / fps);
        while let Some(event) = controller.poll_event() {
            events.push(LoggedEvent { frame: f + 1, event });
        }
    }
    Ok(events)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_example() {
        let s = parse_script(
            "# demo\n0.0 play locomotion\n1.0 param speed 2.5  # faster\n\n3.0 goto jump\n3.5 orbit 3 4\n4 rate 0.5\n5 clip run\n6 param 1\n9 end\n",
        )
        .unwrap();
        assert_eq!(s.len(), 6);
        assert_eq!(s[1].command, Command::Param(Some("speed".into()), 2.5));
        assert_eq!((s[2].line, s[2].time), (5, 3.0));
        assert_eq!(s[3].command, Command::Rate(0.5));
        assert_eq!(s[4].command, Command::Goto("run".into()));
        assert_eq!(s[5].command, Command::Param(None, 1.0));
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("0 play a\n1 jump b\n", "line 2: unknown event 'jump'"),
            ("0 play a\nsoon goto b\n", "line 2: 'soon' is not a time"),
            ("0 play a\n2 goto b\n1 goto c\n", "line 3: time 1 is before"),
            ("0 play a\n1 param speed fast\n", "line 2: 'fast' is not a number"),
            ("0 play a b\n", "line 1: 'play' takes one motion name"),
            (
                "0 play a\n1 key Up\n",
                "line 2: 'key Up' presses a key of the interactive player",
            ),
        ];
        for (text, expected) in cases {
            let err = parse_script(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text:?}: {err}");
        }
    }
}
