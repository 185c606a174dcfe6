//! BVH motion capture files: the hierarchy (joints, offsets, channels) and the motion (one row of
//! channel values per frame), plus forward kinematics.
//!
//! Handles what real files do: tabs anywhere (`Frames:\t195`), exponent notation (`-1.2e-05`),
//! numbers like `.0083333`, six channels on every joint (Bandai Namco), and any rotation order per
//! joint (CMU mixes ZXY and ZYX). Position channels, where a joint has them, replace its offset.

use crate::error::{Context, Error, Result};
use glam::{DQuat, DVec3};
use std::path::Path;

/// One animation channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

/// A joint of the hierarchy. Joints are stored parents first, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    pub name: String,
    pub parent: Option<usize>,
    /// Rest offset from the parent joint, in file units.
    pub offset: DVec3,
    pub channels: Vec<Channel>,
    /// Index of this joint's first channel in a frame row.
    pub first_channel: usize,
    /// Offset of the `End Site` below this joint, if it has one.
    pub end_site: Option<DVec3>,
}

/// A parsed BVH file.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time: f64,
    /// Channel values of all frames, row after row (`frame_count * channel_count` values).
    pub motion: Vec<f64>,
    pub channel_count: usize,
}

/// World transform of one joint: `world = translation + rotation * local`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointTransform {
    pub rotation: DQuat,
    pub translation: DVec3,
}

impl Bvh {
    /// Reads and parses a BVH file; errors name the file and the line.
    pub fn load(path: &Path) -> Result<Bvh> {
        let text = super::read_text(path)?;
        Bvh::parse(&text).with_context(|| format!("parsing BVH file {}", path.display()))
    }

    /// Parses BVH text.
    pub fn parse(text: &str) -> Result<Bvh> {
        let mut tokens = Tokens::new(text);
        tokens.expect("HIERARCHY")?;
        let mut joints = Vec::new();
        let mut channel_count = 0;
        let (line, word) = tokens.next_word()?;
        if word != "ROOT" {
            return Err(Error::malformed(format!("line {line}: expected ROOT, found '{word}'")));
        }
        parse_joint(&mut tokens, None, &mut joints, &mut channel_count)?;
        let (line, word) = tokens.next_word()?;
        if word != "MOTION" {
            return Err(Error::malformed(format!(
                "line {line}: expected MOTION after the hierarchy (only one ROOT is supported), found '{word}'"
            )));
        }
        tokens.expect("Frames:")?;
        let (line, frames) = tokens.next_word()?;
        let frame_count: usize = frames
            .parse()
            .map_err(|_| Error::malformed(format!("line {line}: frame count '{frames}' is not a whole number")))?;
        tokens.expect("Frame")?;
        tokens.expect("Time:")?;
        let frame_time = tokens.number()?;
        if !(frame_time > 0.0 && frame_time.is_finite()) {
            return Err(Error::malformed(format!(
                "line {}: frame time {frame_time} must be positive",
                tokens.line
            )));
        }
        let expected = frame_count * channel_count;
        let mut motion = Vec::with_capacity(expected);
        while let Some((line, word)) = tokens.try_next_word() {
            let value: f64 = word
                .parse()
                .map_err(|_| Error::malformed(format!("line {line}: motion value '{word}' is not a number")))?;
            if !value.is_finite() {
                return Err(Error::malformed(format!(
                    "line {line}: motion value '{word}' is not finite"
                )));
            }
            motion.push(value);
        }
        if motion.len() != expected {
            return Err(Error::malformed(format!(
                "motion has {} values but {frame_count} frames x {channel_count} channels need {expected} \
                 (frame {} is incomplete or extra data follows)",
                motion.len(),
                motion.len() / channel_count.max(1)
            )));
        }
        Ok(Bvh {
            joints,
            frame_time,
            motion,
            channel_count,
        })
    }

    pub fn frame_count(&self) -> usize {
        self.motion.len().checked_div(self.channel_count).unwrap_or(0)
    }

    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time
    }

    /// Index of the joint called `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Channel values of one frame.
    pub fn frame(&self, frame: usize) -> &[f64] {
        &self.motion[frame * self.channel_count..(frame + 1) * self.channel_count]
    }

    /// World transforms of every joint at `frame` (file units). Each joint's local transform is
    /// translation (position channels, or the offset when it has none) then the rotations in
    /// channel order: `T * R1 * R2 * R3` for `CHANNELS ... R1 R2 R3`.
    pub fn world_transforms(&self, frame: usize) -> Vec<JointTransform> {
        let values = self.frame(frame);
        let mut out: Vec<JointTransform> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let mut translation = joint.offset;
            let has_position = joint
                .channels
                .iter()
                .any(|c| matches!(c, Channel::Xposition | Channel::Yposition | Channel::Zposition));
            if has_position {
                translation = DVec3::ZERO;
            }
            let mut rotation = DQuat::IDENTITY;
            for (k, channel) in joint.channels.iter().enumerate() {
                let v = values[joint.first_channel + k];
                match channel {
                    Channel::Xposition => translation.x = v,
                    Channel::Yposition => translation.y = v,
                    Channel::Zposition => translation.z = v,
                    Channel::Xrotation => rotation *= DQuat::from_rotation_x(v.to_radians()),
                    Channel::Yrotation => rotation *= DQuat::from_rotation_y(v.to_radians()),
                    Channel::Zrotation => rotation *= DQuat::from_rotation_z(v.to_radians()),
                }
            }
            let world = match joint.parent {
                None => JointTransform { rotation, translation },
                Some(p) => {
                    let parent = out[p];
                    JointTransform {
                        rotation: (parent.rotation * rotation).normalize(),
                        translation: parent.translation + parent.rotation * translation,
                    }
                }
            };
            out.push(world);
        }
        out
    }

    /// World position of the end site below `joint` at the given world transforms, if it has one.
    pub fn end_site_position(&self, transforms: &[JointTransform], joint: usize) -> Option<DVec3> {
        let t = transforms[joint];
        self.joints[joint].end_site.map(|e| t.translation + t.rotation * e)
    }
}

fn parse_joint(
    tokens: &mut Tokens,
    parent: Option<usize>,
    joints: &mut Vec<BvhJoint>,
    channel_count: &mut usize,
) -> Result<()> {
    let (line, name) = tokens.next_word()?;
    if name == "{" {
        return Err(Error::malformed(format!("line {line}: joint has no name")));
    }
    let index = joints.len();
    joints.push(BvhJoint {
        name: name.to_string(),
        parent,
        offset: DVec3::ZERO,
        channels: Vec::new(),
        first_channel: *channel_count,
        end_site: None,
    });
    tokens.expect("{")?;
    loop {
        let (line, word) = tokens.next_word()?;
        match word {
            "OFFSET" => joints[index].offset = tokens.vec3()?,
            "CHANNELS" => {
                let (line, n) = tokens.next_word()?;
                let n: usize = n
                    .parse()
                    .map_err(|_| Error::malformed(format!("line {line}: channel count '{n}' is not a whole number")))?;
                if n > 6 {
                    return Err(Error::malformed(format!(
                        "line {line}: joint '{name}' declares {n} channels (at most 6)"
                    )));
                }
                let mut channels = Vec::with_capacity(n);
                for _ in 0..n {
                    let (line, c) = tokens.next_word()?;
                    channels.push(match c.to_ascii_lowercase().as_str() {
                        "xposition" => Channel::Xposition,
                        "yposition" => Channel::Yposition,
                        "zposition" => Channel::Zposition,
                        "xrotation" => Channel::Xrotation,
                        "yrotation" => Channel::Yrotation,
                        "zrotation" => Channel::Zrotation,
                        _ => {
                            return Err(Error::malformed(format!(
                                "line {line}: unknown channel '{c}' on joint '{name}'"
                            )))
                        }
                    });
                }
                joints[index].first_channel = *channel_count;
                *channel_count += n;
                joints[index].channels = channels;
            }
            "JOINT" => parse_joint(tokens, Some(index), joints, channel_count)?,
            "End" => {
                tokens.expect("Site")?;
                tokens.expect("{")?;
                tokens.expect("OFFSET")?;
                joints[index].end_site = Some(tokens.vec3()?);
                tokens.expect("}")?;
            }
            "}" => return Ok(()),
            other => {
                return Err(Error::malformed(format!(
                    "line {line}: unexpected '{other}' in joint '{name}'"
                )))
            }
        }
    }
}

/// Whitespace-separated words with their line numbers.
struct Tokens<'a> {
    rest: &'a str,
    line: usize,
}

impl<'a> Tokens<'a> {
    fn new(text: &'a str) -> Self {
        Tokens { rest: text, line: 1 }
    }

    fn try_next_word(&mut self) -> Option<(usize, &'a str)> {
        let start = self.rest.find(|c: char| !c.is_whitespace())?;
        self.line += self.rest[..start].matches('\n').count();
        let rest = &self.rest[start..];
        let end = rest.find(char::is_whitespace).unwrap_or(rest.len());
        self.rest = &rest[end..];
        Some((self.line, &rest[..end]))
    }

    fn next_word(&mut self) -> Result<(usize, &'a str)> {
        let line = self.line;
        self.try_next_word()
            .ok_or_else(|| Error::malformed(format!("line {line}: unexpected end of file")))
    }

    fn expect(&mut self, word: &str) -> Result<()> {
        let (line, found) = self.next_word()?;
        if found != word {
            return Err(Error::malformed(format!(
                "line {line}: expected '{word}', found '{found}'"
            )));
        }
        Ok(())
    }

    fn number(&mut self) -> Result<f64> {
        let (line, word) = self.next_word()?;
        let v: f64 = word
            .parse()
            .map_err(|_| Error::malformed(format!("line {line}: '{word}' is not a number")))?;
        if !v.is_finite() {
            return Err(Error::malformed(format!("line {line}: '{word}' is not finite")));
        }
        Ok(v)
    }

    fn vec3(&mut self) -> Result<DVec3> {
        Ok(DVec3::new(self.number()?, self.number()?, self.number()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A two-joint file in the Bandai Namco style: tabs, exponents, six channels per joint.
    const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 90 -1.5e+00\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\nMOTION\nFrames:\t2\nFrame Time:\t.0333333\n1 90 2 0 0 0 90 0 0\n1 90 2 0 0 90 0 0 0\n";

    #[test]
    fn parses_tabs_exponents_and_kinematics() {
        let bvh = Bvh::parse(SMALL).unwrap();
        assert_eq!(bvh.joints.len(), 2);
        assert_eq!(bvh.joints[0].offset, DVec3::new(0.0, 90.0, -1.5));
        assert_eq!(bvh.channel_count, 9);
        assert_eq!(bvh.frame_count(), 2);
        assert!((bvh.fps() - 30.0).abs() < 1e-3);
        // Frame 0: spine rotated 90 degrees about Z, so its end site (0,5,0) points along -X.
        let t = bvh.world_transforms(0);
        assert!((t[0].translation - DVec3::new(1.0, 90.0, 2.0)).length() < 1e-12);
        assert!((t[1].translation - DVec3::new(1.0, 100.0, 2.0)).length() < 1e-12);
        let end = bvh.end_site_position(&t, 1).unwrap();
        assert!((end - DVec3::new(-4.0, 100.0, 2.0)).length() < 1e-9, "{end}");
        // Frame 1: root rotated 90 degrees about Y: the spine offset (0,10,0) is unchanged,
        // the end site too.
        let t = bvh.world_transforms(1);
        assert!((bvh.end_site_position(&t, 1).unwrap() - DVec3::new(1.0, 105.0, 2.0)).length() < 1e-9);
    }

    #[test]
    fn rotation_order_follows_channel_order() {
        let zxy = SMALL.to_string(); // the spine's channels are Z X Y already
        let zyx = SMALL.replace(
            "CHANNELS 3 Zrotation Xrotation Yrotation",
            "CHANNELS 3 Zrotation Yrotation Xrotation",
        );
        let row = "1 90 2 0 0 0 30 40 50\n";
        let set = |s: &str| s.replace("1 90 2 0 0 0 90 0 0\n1 90 2 0 0 90 0 0 0\n", &format!("{row}{row}"));
        let a = Bvh::parse(&set(&zxy)).unwrap();
        let b = Bvh::parse(&set(&zyx)).unwrap();
        let ra = a.world_transforms(0)[1].rotation;
        let rb = b.world_transforms(0)[1].rotation;
        let z = DQuat::from_rotation_z(30f64.to_radians());
        let expect_a = z * DQuat::from_rotation_x(40f64.to_radians()) * DQuat::from_rotation_y(50f64.to_radians());
        let expect_b = z * DQuat::from_rotation_y(40f64.to_radians()) * DQuat::from_rotation_x(50f64.to_radians());
        assert!(ra.dot(expect_a).abs() > 1.0 - 1e-12);
        assert!(rb.dot(expect_b).abs() > 1.0 - 1e-12);
        assert!(ra.dot(rb).abs() < 0.99);
    }

    #[test]
    fn errors_name_the_line() {
        let bad = SMALL.replace("OFFSET 0 10 0", "OFFSET 0 ten 0");
        let e = Bvh::parse(&bad).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Malformed);
        let e = e.to_string();
        assert!(e.contains("line 8") && e.contains("'ten'"), "{e}");
        let short = SMALL.replace("1 90 2 0 0 90 0 0 0\n", "1 90 2 0\n");
        let e = Bvh::parse(&short).unwrap_err().to_string();
        assert!(e.contains("need 18") && e.contains("frame 1"), "{e}");
        let e = Bvh::parse(&SMALL.replace(
            "Zrotation Xrotation Yrotation\n\t\tEnd",
            "Zrotation Wrotation Yrotation\n\t\tEnd",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("unknown channel 'Wrotation'"), "{e}");
        let e = Bvh::load(Path::new("/nonexistent/x.bvh")).unwrap_err();
        assert_eq!(e.kind(), crate::ErrorKind::Io);
        assert!(e.to_string().contains("/nonexistent/x.bvh"), "{e}");
    }

    #[test]
    fn real_files_parse_when_present() {
        let Some(data) = crate::fixtures::shared_data_dir() else {
            eprintln!("note: shared/data not found, skipping real BVH files");
            return;
        };
        let cases = [
            (
                "bandai-namco-motion-1/dataset-1_walk_normal_001.bvh",
                195,
                22,
                132,
                30.0,
            ),
            ("cmu-mocap-bvh/02_01.bvh", 343, 31, 96, 120.0),
            ("cmu-mocap-bvh/131_01.bvh", 994, 31, 96, 120.0),
        ];
        for (file, frames, joints, channels, fps) in cases {
            let bvh = Bvh::load(&data.join(file)).unwrap();
            assert_eq!(bvh.frame_count(), frames, "{file}");
            assert_eq!(bvh.joints.len(), joints, "{file}");
            assert_eq!(bvh.channel_count, channels, "{file}");
            assert!((bvh.fps() - fps).abs() < 0.05, "{file}: {}", bvh.fps());
        }
    }
}
