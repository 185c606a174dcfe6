//! Control scripts for the runtime's motion controller: one timed command per line, for
//! `surfpack play`, tests and pipelines.
//!
//! ```text
//! # time (s)  command
//! 0.0 play locomotion        # start playing a motion (first line, at time 0)
//! 1.0 param speed 2.5        # set a parameter by its axis name
//! 3.0 goto jump              # request a transition
//! 4.0 rate 0.5               # playback speed multiplier
//! ```
//!
//! Blank lines and `#` comments are ignored. Times never decrease. Errors name the line.

use crate::error::{Error, OrFail, Result};
use surfpack_runtime::{Controller, ControllerConfig, Event, Motion, Pack};

/// One command of a script.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    Play(String),
    Param(String, f32),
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

/// Parses a script. The first command must be `play` at time 0.
pub fn parse_script(text: &str) -> Result<Vec<TimedCommand>> {
    let mut out: Vec<TimedCommand> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let body = raw.split('#').next().unwrap_or("").trim();
        if body.is_empty() {
            continue;
        }
        let words: Vec<&str> = body.split_whitespace().collect();
        let fail = |why: String| -> Result<Vec<TimedCommand>> {
            Err(Error::invalid(format!("line {line}: {why} (in '{}')", raw.trim())))
        };
        let time: f64 = match words[0].parse() {
            Ok(t) if f64::is_finite(t) && t >= 0.0 => t,
            _ => return fail(format!("'{}' is not a time in seconds", words[0])),
        };
        if let Some(prev) = out.last() {
            if time < prev.time {
                return fail(format!("time {time} is before the previous command's {}", prev.time));
            }
        }
        let number = |w: &str| -> Option<f32> { w.parse::<f32>().ok().filter(|v| v.is_finite()) };
        let command = match (words.get(1).copied(), &words[2..]) {
            (Some("play"), [name]) => Command::Play(name.to_string()),
            (Some("goto"), [name]) => Command::Goto(name.to_string()),
            (Some("param"), [name, value]) => match number(value) {
                Some(v) => Command::Param(name.to_string(), v),
                None => return fail(format!("'{value}' is not a number")),
            },
            (Some("rate"), [value]) => match number(value) {
                Some(v) if v >= 0.0 => Command::Rate(v),
                _ => return fail(format!("'{value}' is not a rate >= 0")),
            },
            (Some(c @ ("play" | "goto")), _) => return fail(format!("'{c}' takes one motion name")),
            (Some("param"), _) => return fail("'param' takes a parameter name and a value".into()),
            (Some("rate"), _) => return fail("'rate' takes one number".into()),
            (Some(other), _) => return fail(format!("unknown command '{other}' (play, param, goto, rate)")),
            (None, _) => return fail("a time needs a command".into()),
        };
        if out.is_empty() && !(matches!(command, Command::Play(_)) && time == 0.0) {
            return fail("the first command must be 'play MOTION' at time 0".into());
        }
        if !out.is_empty() && matches!(command, Command::Play(_)) {
            return fail("'play' starts the script; use 'goto' to change motion".into());
        }
        out.push(TimedCommand { line, time, command });
    }
    if out.is_empty() {
        return Err(Error::invalid(
            "the script has no commands (it must start with '0 play MOTION')",
        ));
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
            Command::Param(n, _) => {
                if axis_of(pack, n).is_none() {
                    return Err(Error::invalid(format!(
                        "line {}: no parameter named '{n}' in any space of the pack",
                        c.line
                    )));
                }
            }
            Command::Rate(_) => {}
        }
    }
    let Some(TimedCommand {
        command: Command::Play(first),
        line,
        ..
    }) = script.first()
    else {
        return Err(Error::invalid("the script must start with 'play'"));
    };
    let mut controller =
        Controller::new(pack, motion(*line, first)?, config).or_fail(Error::invalid, "cannot start the controller")?;
    let mut parameter = controller.parameter_target();
    let n = pack.vertex_count();
    let (mut out, mut scratch) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut decode = surfpack_runtime::ScratchBuffer::for_pack(pack);
    let mut next = 1;
    let mut events = Vec::new();
    for f in 0..frames {
        let t = f as f64 / fps as f64;
        while next < script.len() && script[next].time <= t + 1e-9 {
            let c = &script[next];
            match &c.command {
                Command::Goto(name) => controller.request(pack, motion(c.line, name)?),
                Command::Param(name, v) => {
                    parameter[axis_of(pack, name).unwrap_or(0)] = *v;
                    controller.set_parameter(parameter);
                }
                Command::Rate(r) => controller.set_rate(*r),
                Command::Play(_) => unreachable!("parse_script allows one play, first"),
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
        let s =
            parse_script("# demo\n0.0 play locomotion\n1.0 param speed 2.5  # faster\n\n3.0 goto jump\n4 rate 0.5\n")
                .unwrap();
        assert_eq!(s.len(), 4);
        assert_eq!(s[1].command, Command::Param("speed".into(), 2.5));
        assert_eq!((s[2].line, s[2].time), (5, 3.0));
        assert_eq!(s[3].command, Command::Rate(0.5));
    }

    #[test]
    fn errors_name_the_line() {
        let cases = [
            ("0 play a\n1 jump b\n", "line 2: unknown command 'jump'"),
            ("0 play a\nsoon goto b\n", "line 2: 'soon' is not a time"),
            ("0 play a\n2 goto b\n1 goto c\n", "line 3: time 1 is before"),
            ("0 play a\n1 param speed fast\n", "line 2: 'fast' is not a number"),
            (
                "1 play a\n",
                "line 1: the first command must be 'play MOTION' at time 0",
            ),
            ("0 play a\n1 play b\n", "line 2: 'play' starts the script"),
            ("0 play a b\n", "line 1: 'play' takes one motion name"),
            ("# nothing\n", "no commands"),
        ];
        for (text, expected) in cases {
            let err = parse_script(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text:?}: {err}");
        }
    }
}
