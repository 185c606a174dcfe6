//! The control-script dialect: timed events, one per line, read by both `surfpack play` and
//! `surfpack-player` (one parser, here, so the two cannot drift apart). Spec: docs/SCRIPTS.md.
//!
//! ```text
//! # seconds  event
//! 0.0 play locomotion   # start a motion (space or clip) afresh: a cut, at the world origin
//! 1.0 param speed 2.5   # request a parameter by its axis name ...
//! 1.5 param 2.5         # ... or the first axis of the space playing
//! 3.0 goto jump         # request a transition to a motion
//! 3.5 clip run          # the same as goto, by a clip's name
//! 4.0 rate 0.5          # playback speed multiplier (>= 0)
//! 4.5 key Space         # press a player key (player only)
//! 5.0 orbit 30 -10      # camera yaw and pitch in degrees (player only: no effect on motion)
//! 5.5 zoom 2            # camera wheel notches (player only)
//! 9.0 end               # the script's length (where `--loop` starts it again)
//! ```
//!
//! Times are seconds from the start and never decrease; `#` starts a comment; blank lines are
//! skipped. [`parse`] is an iterator over the lines: no allocation, names borrowed from the
//! text, each error naming its line.

use core::fmt;

/// Most words on one line (time, event, two arguments).
const MAX_WORDS: usize = 4;

/// One event of a script, names borrowed from its text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScriptEvent<'a> {
    /// Start playing a motion afresh (a cut, not a transition).
    Play(&'a str),
    /// Request a transition to a motion (space or clip).
    Goto(&'a str),
    /// Request a clip by name (under the motion controller the same as [`ScriptEvent::Goto`]).
    Clip(&'a str),
    /// Request a parameter value: the axis called `name`, or the first axis of the space playing.
    Param { name: Option<&'a str>, value: f32 },
    /// Playback speed multiplier, `>= 0`.
    Rate(f32),
    /// Press a player key (the player's key names: `Space`, `Up`, `3`, ...).
    Key(&'a str),
    /// Turn the camera by degrees.
    Orbit { yaw: f32, pitch: f32 },
    /// Zoom by wheel notches (positive is closer).
    Zoom(f32),
    /// The end of the script: its length in seconds.
    End,
}

impl ScriptEvent<'_> {
    /// The event's keyword as written in scripts.
    pub fn keyword(&self) -> &'static str {
        match self {
            ScriptEvent::Play(_) => "play",
            ScriptEvent::Goto(_) => "goto",
            ScriptEvent::Clip(_) => "clip",
            ScriptEvent::Param { .. } => "param",
            ScriptEvent::Rate(_) => "rate",
            ScriptEvent::Key(_) => "key",
            ScriptEvent::Orbit { .. } => "orbit",
            ScriptEvent::Zoom(_) => "zoom",
            ScriptEvent::End => "end",
        }
    }

    /// Whether the event only moves the player's camera (no effect on the motion).
    pub fn is_camera(&self) -> bool {
        matches!(self, ScriptEvent::Orbit { .. } | ScriptEvent::Zoom(_))
    }
}

/// An event at a time, with the 1-based line it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptLine<'a> {
    pub line: usize,
    /// Seconds from the start.
    pub time: f64,
    pub event: ScriptEvent<'a>,
}

/// What is wrong with a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ScriptErrorKind<'a> {
    /// The first word is not a number of seconds.
    NotATime(&'a str),
    /// The time is negative or not finite.
    BadTime(f64),
    /// The time is before the previous event's.
    TimeGoesBack { time: f64, previous: f64 },
    /// A time with nothing after it.
    MissingEvent,
    /// The event keyword is not one of the dialect's.
    UnknownEvent(&'a str),
    /// Wrong number of arguments; `usage` shows the right form.
    Arguments { event: &'static str, usage: &'static str },
    /// An argument that should be a finite number.
    NotANumber(&'a str),
    /// A negative playback rate.
    NegativeRate(f32),
    /// An event after `end`.
    AfterEnd,
}

/// A line of a script that does not parse.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScriptError<'a> {
    /// 1-based line number.
    pub line: usize,
    pub kind: ScriptErrorKind<'a>,
}

const EVENTS: &str = "play, goto, clip, param, rate, key, orbit, zoom or end";

impl fmt::Display for ScriptErrorKind<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            ScriptErrorKind::NotATime(w) => write!(f, "'{w}' is not a time in seconds"),
            ScriptErrorKind::BadTime(t) => write!(f, "time {t} must be a finite number of seconds >= 0"),
            ScriptErrorKind::TimeGoesBack { time, previous } => {
                write!(f, "time {time} is before the previous event's {previous}")
            }
            ScriptErrorKind::MissingEvent => write!(f, "missing event after the time ({EVENTS})"),
            ScriptErrorKind::UnknownEvent(w) => write!(f, "unknown event '{w}' (expected {EVENTS})"),
            ScriptErrorKind::Arguments { event, usage } => write!(f, "'{event}' takes {usage}"),
            ScriptErrorKind::NotANumber(w) => write!(f, "'{w}' is not a number"),
            ScriptErrorKind::NegativeRate(r) => write!(f, "rate {r} must be >= 0"),
            ScriptErrorKind::AfterEnd => write!(f, "an event after 'end'"),
        }
    }
}

impl fmt::Display for ScriptError<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.kind)
    }
}

/// The events of `text`, in order; see the module documentation for the dialect.
pub fn parse(text: &str) -> ScriptLines<'_> {
    ScriptLines {
        lines: text.lines(),
        line: 0,
        previous: 0.0,
        ended: false,
    }
}

/// Iterator over a script's events ([`parse`]).
#[derive(Debug, Clone)]
pub struct ScriptLines<'a> {
    lines: core::str::Lines<'a>,
    line: usize,
    previous: f64,
    ended: bool,
}

impl<'a> Iterator for ScriptLines<'a> {
    type Item = Result<ScriptLine<'a>, ScriptError<'a>>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            let raw = self.lines.next()?;
            self.line += 1;
            let body = raw.split('#').next().unwrap_or("").trim();
            if body.is_empty() {
                continue;
            }
            let line = self.line;
            let result = parse_line(body, self.previous, self.ended)
                .map(|(time, event)| {
                    self.previous = time;
                    self.ended |= event == ScriptEvent::End;
                    ScriptLine { line, time, event }
                })
                .map_err(|kind| ScriptError { line, kind });
            return Some(result);
        }
    }
}

fn number(word: &str) -> Result<f32, ScriptErrorKind<'_>> {
    word.parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or(ScriptErrorKind::NotANumber(word))
}

fn parse_line(body: &str, previous: f64, ended: bool) -> Result<(f64, ScriptEvent<'_>), ScriptErrorKind<'_>> {
    let mut words = [""; MAX_WORDS];
    let mut count = 0;
    for word in body.split_whitespace() {
        // One more than any event takes is enough to say "wrong arguments".
        if count == MAX_WORDS {
            count += 1;
            break;
        }
        words[count] = word;
        count += 1;
    }
    let time: f64 = words[0].parse().map_err(|_| ScriptErrorKind::NotATime(words[0]))?;
    if !time.is_finite() || time < 0.0 {
        return Err(ScriptErrorKind::BadTime(time));
    }
    if time < previous {
        return Err(ScriptErrorKind::TimeGoesBack { time, previous });
    }
    if ended {
        return Err(ScriptErrorKind::AfterEnd);
    }
    if count < 2 {
        return Err(ScriptErrorKind::MissingEvent);
    }
    let keyword = words[1];
    let args = &words[2..count.min(MAX_WORDS)];
    let extra = count > MAX_WORDS;
    let usage = |event: &'static str, usage: &'static str| ScriptErrorKind::Arguments { event, usage };
    let event = match (keyword, args, extra) {
        ("play", &[name], false) => ScriptEvent::Play(name),
        ("goto", &[name], false) => ScriptEvent::Goto(name),
        ("clip", &[name], false) => ScriptEvent::Clip(name),
        ("key", &[name], false) => ScriptEvent::Key(name),
        ("param", &[value], false) => ScriptEvent::Param {
            name: None,
            value: number(value)?,
        },
        ("param", &[name, value], false) => ScriptEvent::Param {
            name: Some(name),
            value: number(value)?,
        },
        ("rate", &[value], false) => match number(value)? {
            r if r >= 0.0 => ScriptEvent::Rate(r),
            r => return Err(ScriptErrorKind::NegativeRate(r)),
        },
        ("orbit", &[yaw, pitch], false) => ScriptEvent::Orbit {
            yaw: number(yaw)?,
            pitch: number(pitch)?,
        },
        ("zoom", &[notches], false) => ScriptEvent::Zoom(number(notches)?),
        ("end", &[], false) => ScriptEvent::End,
        ("play", ..) => return Err(usage("play", "one motion name: play MOTION")),
        ("goto", ..) => return Err(usage("goto", "one motion name: goto MOTION")),
        ("clip", ..) => return Err(usage("clip", "one clip name: clip NAME")),
        ("key", ..) => return Err(usage("key", "one key name, e.g. key Up")),
        ("param", ..) => return Err(usage("param", "VALUE or NAME VALUE, e.g. param speed 2.5")),
        ("rate", ..) => return Err(usage("rate", "one number, e.g. rate 0.5")),
        ("orbit", ..) => return Err(usage("orbit", "2 arguments: orbit YAW_DEGREES PITCH_DEGREES")),
        ("zoom", ..) => return Err(usage("zoom", "1 argument: zoom NOTCHES")),
        ("end", ..) => return Err(usage("end", "no arguments")),
        (other, ..) => return Err(ScriptErrorKind::UnknownEvent(other)),
    };
    Ok((time, event))
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;
    use std::vec::Vec;

    fn events(text: &str) -> Vec<(usize, f64, ScriptEvent<'_>)> {
        parse(text)
            .map(|l| l.map(|l| (l.line, l.time, l.event)))
            .collect::<Result<_, _>>()
            .unwrap()
    }

    #[test]
    fn parses_every_event_kind() {
        let text = "# demo\n\n0 play locomotion\n0.5 key Space # pause\n1 param speed 1.6\n1.5 param 2.5\n\
                    2 goto jump\n2.5 clip run\n3 rate 0.5\n3.5 orbit 30 -10\n4 zoom -1.5\n9 end\n";
        assert_eq!(
            events(text),
            [
                (3, 0.0, ScriptEvent::Play("locomotion")),
                (4, 0.5, ScriptEvent::Key("Space")),
                (
                    5,
                    1.0,
                    ScriptEvent::Param {
                        name: Some("speed"),
                        value: 1.6
                    }
                ),
                (6, 1.5, ScriptEvent::Param { name: None, value: 2.5 }),
                (7, 2.0, ScriptEvent::Goto("jump")),
                (8, 2.5, ScriptEvent::Clip("run")),
                (9, 3.0, ScriptEvent::Rate(0.5)),
                (
                    10,
                    3.5,
                    ScriptEvent::Orbit {
                        yaw: 30.0,
                        pitch: -10.0
                    }
                ),
                (11, 4.0, ScriptEvent::Zoom(-1.5)),
                (12, 9.0, ScriptEvent::End),
            ]
        );
    }

    #[test]
    fn malformed_lines_report_their_line_and_reason() {
        let cases = [
            ("0 key Space\nabc key Up\n", 2, "'abc' is not a time"),
            ("1.0 key Space\n\n0.5 key Up\n", 3, "before the previous event's 1"),
            ("0 key\n", 1, "'key' takes one key name"),
            ("# c\n0 jump\n", 2, "unknown event 'jump'"),
            ("0 orbit 10\n", 1, "'orbit' takes 2 arguments"),
            ("0 zoom lots\n", 1, "'lots' is not a number"),
            ("\n\n\n-1 key Up\n", 4, ">= 0"),
            ("0 key Up\n2.0\n", 2, "missing event"),
            ("nan key Up\n", 1, "finite"),
            ("0 goto\n", 1, "'goto' takes one motion name"),
            ("0 play a b\n", 1, "'play' takes one motion name"),
            ("0 param\n", 1, "'param' takes VALUE or NAME VALUE"),
            ("0 param speed fast\n", 1, "'fast' is not a number"),
            ("0 param a b c\n", 1, "'param' takes"),
            ("0 param a b c d e f\n", 1, "'param' takes"),
            ("0 rate -1\n", 1, "rate -1 must be >= 0"),
            ("0 end now\n", 1, "'end' takes no arguments"),
            ("5 end\n6 goto a\n", 2, "after 'end'"),
        ];
        for (text, line, needle) in cases {
            let e = parse(text).find_map(Result::err).expect(text);
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.to_string().contains(needle), "{text:?}: {e}");
        }
    }
}
