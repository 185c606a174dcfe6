//! Recording and replaying input: every frame's time step and input events, encoded with
//! postcard. A replay drives the app exactly as the recorded session did.

use crate::input::Input;
use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Identifies a recording file and its layout version.
const MAGIC: [u8; 8] = *b"SPREC\0\0\x01";

/// One presented frame: the inputs applied before it, then the time step after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordedFrame {
    pub inputs: Vec<Input>,
    /// Seconds the clock advanced after this frame.
    pub dt: f32,
}

/// A whole recorded session.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Recording {
    pub frames: Vec<RecordedFrame>,
}

#[derive(Serialize, Deserialize)]
struct File {
    magic: [u8; 8],
    recording: Recording,
}

impl Recording {
    pub fn push(&mut self, inputs: Vec<Input>, dt: f32) {
        self.frames.push(RecordedFrame { inputs, dt });
    }

    /// The postcard bytes of this recording.
    pub fn to_bytes(&self) -> Vec<u8> {
        postcard::to_stdvec(&File {
            magic: MAGIC,
            recording: self.clone(),
        })
        .expect("serializing to a Vec cannot fail")
    }

    /// Decodes bytes written by [`Recording::to_bytes`].
    pub fn from_bytes(bytes: &[u8]) -> anyhow::Result<Recording> {
        if bytes.len() < MAGIC.len() || bytes[..MAGIC.len()] != MAGIC {
            bail!("not a surfpack-player recording (bad magic)");
        }
        let file: File = postcard::from_bytes(bytes).context("corrupt recording")?;
        if let Some((i, f)) = file
            .recording
            .frames
            .iter()
            .enumerate()
            .find(|(_, f)| !(f.dt.is_finite() && f.dt >= 0.0))
        {
            bail!("corrupt recording: frame {i} has time step {}", f.dt);
        }
        Ok(file.recording)
    }

    /// Writes the recording atomically (an existing file stays intact on error).
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        surfpack_formats::write::write_atomic(path, &self.to_bytes())
            .with_context(|| format!("writing recording {}", path.display()))
    }

    pub fn load(path: &Path) -> anyhow::Result<Recording> {
        let bytes = std::fs::read(path).with_context(|| format!("reading recording {}", path.display()))?;
        Recording::from_bytes(&bytes).with_context(|| format!("recording {}", path.display()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::Key;

    #[test]
    fn round_trips_and_rejects_garbage() {
        let mut r = Recording::default();
        r.push(vec![Input::Key(Key::Up), Input::Clip("run".into())], 1.0 / 60.0);
        r.push(vec![], 0.02);
        r.push(vec![Input::Orbit { yaw: 3.0, pitch: -1.0 }, Input::Zoom(1.0)], 0.016);
        let bytes = r.to_bytes();
        assert_eq!(Recording::from_bytes(&bytes).unwrap(), r);
        assert!(Recording::from_bytes(b"hello").is_err());
        assert!(Recording::from_bytes(&bytes[..bytes.len() - 3]).is_err());
    }
}
