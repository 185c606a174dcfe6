//! Fuzzing on stable Rust, in-process: mutated packs through validation and playback, mutated
//! sources (glTF JSON and binary chunks, OBJ, manifests) through the builder. Each case runs
//! under `catch_unwind` (a panic is counted, with its message and case) and a watchdog thread
//! (a case that runs past the time limit is a hang: reported, then the process exits). The
//! long runs are `cargo run --release -p surfpack-tests --example fuzz`; `tests/tests/all/fuzz.rs`
//! runs a few thousand cases.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use surfpack_formats::Checksum;
use surfpack_formats::{Header, HEADER_LEN, MAX_MAGNITUDE};
use surfpack_runtime::{ClipPlayer, Controller, ControllerConfig, Motion, Pack, ScratchBuffer, MIN_PAGE_WORDS};

/// splitmix64: small, fast and deterministic, so a failing case reproduces from its seed.
#[derive(Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next_u64() % n as u64) as usize
        }
    }
    pub fn chance(&mut self, percent: u64) -> bool {
        self.next_u64() % 100 < percent
    }
    /// A hostile float: NaN, infinities, extremes, tiny, or an ordinary value.
    pub fn float(&mut self) -> f32 {
        const SPECIAL: [f32; 14] = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::MAX,
            -3e38,
            1e30,
            -1e30,
            1e7,
            1e-40,
            0.0,
            -0.0,
            -1.0,
            1.0,
            65535.0,
        ];
        match self.next_u64() % 4 {
            0 => SPECIAL[self.below(SPECIAL.len())],
            1 => f32::from_bits(self.next_u64() as u32),
            _ => (self.next_u64() % 4000) as f32 / 100.0 - 20.0,
        }
    }
    /// A hostile u32: 0, 1, extremes, a small count, or random.
    pub fn word(&mut self) -> u32 {
        const SPECIAL: [u32; 8] = [0, 1, 2, 3, u32::MAX, u32::MAX - 1, 0x7fff_ffff, 0x8000_0000];
        match self.next_u64() % 3 {
            0 => SPECIAL[self.below(SPECIAL.len())],
            1 => self.below(64) as u32,
            _ => self.next_u64() as u32,
        }
    }
}

/// What a run found.
#[derive(Debug, Default, Clone)]
pub struct Tally {
    pub cases: u64,
    /// Packs that opened / sources that built.
    pub accepted: u64,
    pub rejected: u64,
    pub panics: u64,
    /// Accepted packs that played a non-finite or out-of-bounds coordinate.
    pub non_finite: u64,
    /// Rejections whose message says nothing (rancor's "failed without error information").
    pub unexplained: u64,
    pub slowest: Duration,
    /// The first few failures, with the case number to reproduce.
    pub failures: Vec<String>,
}

impl Tally {
    fn fail(&mut self, what: String) {
        if self.failures.len() < 20 {
            self.failures.push(what);
        }
    }

    /// Whether nothing went wrong.
    pub fn clean(&self) -> bool {
        self.panics == 0 && self.non_finite == 0 && self.unexplained == 0
    }
}

/// Peak resident memory of this process so far (`VmHWM`), in bytes; 0 where unknown.
pub fn peak_rss() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|k| k.parse::<u64>().ok()))
        })
        .map_or(0, |kb| kb * 1024)
}

/// A watchdog: [`Watchdog::start`] marks a case as running; if one runs longer than the limit
/// the process prints the case and exits with status 3 (a hang).
pub struct Watchdog {
    started_ms: Arc<AtomicU64>,
    case: Arc<AtomicU64>,
    epoch: Instant,
}

impl Watchdog {
    pub fn new(limit: Duration, label: &'static str) -> Watchdog {
        let started_ms = Arc::new(AtomicU64::new(u64::MAX));
        let case = Arc::new(AtomicU64::new(0));
        let epoch = Instant::now();
        let (s, c) = (started_ms.clone(), case.clone());
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            let start = s.load(Ordering::Relaxed);
            let now = epoch.elapsed().as_millis() as u64;
            if start != u64::MAX && now.saturating_sub(start) > limit.as_millis() as u64 {
                eprintln!(
                    "HANG: {label} case {} ran for more than {:?}",
                    c.load(Ordering::Relaxed),
                    limit
                );
                std::process::exit(3);
            }
        });
        Watchdog {
            started_ms,
            case,
            epoch,
        }
    }

    pub fn start(&self, case: u64) {
        self.case.store(case, Ordering::Relaxed);
        self.started_ms
            .store(self.epoch.elapsed().as_millis() as u64, Ordering::Relaxed);
    }

    pub fn stop(&self) {
        self.started_ms.store(u64::MAX, Ordering::Relaxed);
    }
}

/// Keeps panics quiet (they are counted) while fuzzing; the message goes to the tally.
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|_| {}));
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into())
}

/// Vertices of the demo-like seed pack (the performer meshes cleanly from about 2000).
pub const SEED_VERTICES: usize = 2000;

/// Seed packs, built in-process once per process: the coded, skinned and modal fixtures
/// (`formats/tests/data/coded.pack`, `skinned.pack`, `modal.pack`), a small walking tube (48 vertices: a locomotion space,
/// transitions and bridges) on the u16 grid and coded, and the demo-like performer
/// ([`SEED_VERTICES`], coded; the last seed).
pub fn seed_packs() -> &'static [Vec<u8>] {
    static SEEDS: std::sync::OnceLock<Vec<Vec<u8>>> = std::sync::OnceLock::new();
    SEEDS.get_or_init(|| {
        use surfpack_offline::build::demo;
        use surfpack_offline::encode::encode_character_with;
        use surfpack_offline::fixtures::tube::Tube;
        use surfpack_offline::motion::stage::encode_motion_sections_at;
        let mut seeds =
            vec![
                std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../formats/tests/data/coded.pack"))
                    .expect("formats/tests/data/coded.pack"),
            ];
        let (spaces, transitions) = demo::demo_motion_sections();
        let encode = |mut character: surfpack_offline::Character, tolerance: f32| {
            encode_motion_sections_at(
                &mut character,
                &spaces,
                Some(&transitions),
                tolerance,
                &surfpack_offline::progress::Silent,
            )
            .expect("motion sections")
            .0
        };
        let tube = Tube { rings: 8, segments: 6 }.character("tube");
        let tube_spaces = [surfpack_offline::motion::spec::SpaceEntry::new(
            demo::DEMO_SPACE,
            &["walk", "run"],
            "speed",
        )];
        for tolerance in [0.0, 1e-3] {
            let (bytes, _, _) = encode_motion_sections_at(
                &mut tube.clone(),
                &tube_spaces,
                Some(&transitions),
                tolerance,
                &surfpack_offline::progress::Silent,
            )
            .expect("tube motion sections");
            seeds.push(bytes);
        }
        // Format 8's compact lists: a painted tube (colours from a palette, every render vertex
        // its own position: an index list of width 0) and the Fox (texture coordinates as a
        // palette, a first-use position map, triangle-coded render triangles, a texture).
        let mut painted = Tube { rings: 8, segments: 6 }.character("painted");
        let mut layout = surfpack_offline::character::identity_layout(painted.vertex_count, &painted.triangles);
        let palette = [[1.0, 0.5, 0.0, 1.0], [0.2, 0.4, 0.6, 1.0], [0.0, 0.0, 0.0, 0.5]];
        layout.colors = Some((0..painted.vertex_count).map(|v| palette[v % 3]).collect());
        painted.render = Some(layout);
        seeds.push(encode_character_with(&painted, 1e-3).expect("painted tube").0);
        let fox = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/Fox.glb");
        let mut fox = surfpack_offline::import::gltf::load(&fox, &Default::default()).expect("tests/data/Fox.glb");
        let tolerance = surfpack_offline::import::weld::default_tolerance(&fox);
        surfpack_offline::import::weld::weld(&mut fox, tolerance);
        // Format 13: the builder's triangle walk and numbering, so the seed's position map is a
        // first-use list and its render triangles triangle-coded.
        surfpack_offline::build::pipeline::compact_render_layout(&mut fox, false, false, true);
        fox.sequences.truncate(1);
        fox.sequences[0].frames.truncate(4);
        seeds.push(encode_character_with(&fox, 1e-3).expect("Fox").0);
        // Format 9's skinned clips: the reference reader's skinned fixture (a bending strip).
        seeds.push(
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../formats/tests/data/skinned.pack"))
                .expect("formats/tests/data/skinned.pack"),
        );
        // Format 11's modal clips: the reference reader's modal fixture (a swaying strip).
        seeds.push(
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../formats/tests/data/modal.pack"))
                .expect("formats/tests/data/modal.pack"),
        );
        // The large demo-like seed stays last (fuzz_packs picks it one case in ten).
        seeds.push(encode(
            demo::demo_character(SEED_VERTICES).expect("demo performer"),
            1e-3,
        ));
        seeds
    })
}

/// Mutates a pack's payload in place: structure-aware at the level of the archive's aligned
/// words (rkyv keeps fields at their natural alignment, so an aligned word is a whole f32, u32,
/// length or relative pointer), plus bit flips, copies and truncation. Then the header's length
/// and checksum are made to match (mostly), so the mutation reaches archive and semantic
/// validation rather than stopping at the checksum.
pub fn mutate_pack(seed: &[u8], rng: &mut Rng) -> Vec<u8> {
    let mut bytes = seed.to_vec();
    let payload_len = bytes.len() - HEADER_LEN;
    let most = if rng.chance(20) { 12 } else { 3 };
    let edits = 1 + rng.below(most);
    for _ in 0..edits {
        let len = bytes.len() - HEADER_LEN;
        if len < 8 {
            break;
        }
        let word = HEADER_LEN + 4 * rng.below(len / 4);
        match rng.below(8) {
            0..=2 => bytes[word..word + 4].copy_from_slice(&rng.float().to_le_bytes()),
            3 | 4 => bytes[word..word + 4].copy_from_slice(&rng.word().to_le_bytes()),
            5 => {
                // A length or offset nudged by a little.
                let v = u32::from_le_bytes(bytes[word..word + 4].try_into().unwrap());
                let d = rng.below(9) as i64 - 4;
                bytes[word..word + 4].copy_from_slice(&((v as i64 + d) as u32).to_le_bytes());
            }
            6 => {
                let bit = rng.below(len * 8);
                bytes[HEADER_LEN + bit / 8] ^= 1 << (bit % 8);
            }
            _ => {
                // A chunk copied over another.
                let n = 1 + rng.below(64.min(len));
                let from = HEADER_LEN + rng.below(len - n + 1);
                let to = HEADER_LEN + rng.below(len - n + 1);
                let chunk = bytes[from..from + n].to_vec();
                bytes[to..to + n].copy_from_slice(&chunk);
            }
        }
    }
    if rng.chance(3) {
        let keep = HEADER_LEN + rng.below(payload_len);
        bytes.truncate(keep);
    }
    if !rng.chance(3) {
        // The archive's length as the seed's header has it (sometimes nudged or random).
        let mut archive_len = u64::from_le_bytes(bytes[32..40].try_into().unwrap()) as usize;
        if rng.chance(2) {
            archive_len = rng.word() as usize;
        } else if rng.chance(2) {
            archive_len = (archive_len as i64 + rng.below(33) as i64 - 16).max(0) as usize;
        }
        let header = Header::for_payload(&bytes[HEADER_LEN..], archive_len);
        bytes[..HEADER_LEN].copy_from_slice(&header.to_bytes());
    }
    bytes
}

/// Opens `bytes` and, when it opens, plays it: every clip through a [`ClipPlayer`] and every
/// motion through a [`Controller`] with random `dt`, parameters, rates and requests. Returns
/// `Ok(true)` if it opened and played within bounds, `Ok(false)` if refused with a message,
/// `Err` with what went wrong otherwise.
pub fn open_and_play(bytes: &[u8], rng: &mut Rng, frames: usize) -> Result<bool, String> {
    let aligned = surfpack_formats::write::aligned_copy(bytes);
    // The same bytes read from storage without a map, through a page of a random size: they
    // must open exactly when the mapped bytes do and play the same bits.
    let store: &[u8] = &aligned;
    let page_words = [MIN_PAGE_WORDS, 61, 4096][rng.below(3)];
    let mut page = vec![0u16; page_words];
    let mut index = vec![0u8; aligned.len() + 16];
    let streamed = Pack::from_storage(&store, &mut index, &mut page, Checksum::Verify);
    let pack = match Pack::from_bytes(&aligned[..]) {
        Ok(p) => p,
        Err(e) => {
            let text = e.to_string();
            if text.contains("without error information") || text.trim().is_empty() {
                return Err(format!("unexplained rejection: {text}"));
            }
            return match streamed {
                Ok(_) => Err(format!("opened from storage, refused in memory: {text}")),
                Err(_) => Ok(false),
            };
        }
    };
    let streamed = streamed.map_err(|e| format!("opened in memory, refused from storage: {e}"))?;
    let n = pack.vertex_count();
    if n > 1 << 20 {
        return Err(format!("accepted a pack of {n} vertices"));
    }
    let layout = walk_layout(&pack)?;
    if walk_layout(&streamed)? != layout {
        return Err("read another topology or render layout from storage than in memory".into());
    }
    let mapped_frames = play(&pack, &mut ScratchBuffer::for_pack(&pack), &mut rng.clone(), frames)?;
    let streamed_frames = play(
        &streamed,
        &mut ScratchBuffer::with_page_words(&streamed, page_words),
        rng,
        frames,
    )
    .map_err(|e| format!("from storage: {e}"))?;
    if mapped_frames != streamed_frames {
        return Err(format!(
            "played other frames from storage (page of {page_words} words) than in memory"
        ));
    }
    Ok(true)
}

/// Reads every triangle and every render vertex's attributes of an accepted pack, as a player
/// or an exporter does, and checks each index is in range; returns a digest of what it read.
fn walk_layout(pack: &Pack) -> Result<u64, String> {
    let n = pack.vertex_count() as u32;
    let mut digest = 0u64;
    let mut mix = |v: u32| digest = (digest ^ v as u64).wrapping_mul(0x0100_0000_01b3);
    for (i, t) in pack.triangles().enumerate() {
        if let Some(c) = t.iter().find(|&&c| c >= n) {
            return Err(format!("triangle {i} of an accepted pack uses vertex {c} of {n}"));
        }
        t.iter().for_each(|&c| mix(c));
    }
    let Some(render) = pack.render() else {
        return Ok(digest);
    };
    let count = render.vertex_count();
    if render.triangles().len() != pack.triangle_count() {
        return Err("an accepted render layout has another triangle count".into());
    }
    for (i, (t, welded)) in render.triangles().zip(pack.triangles()).enumerate() {
        if let Some(c) = t.iter().find(|&&c| c as usize >= count) {
            return Err(format!(
                "render triangle {i} of an accepted pack uses render vertex {c} of {count}"
            ));
        }
        if t.map(|c| render.position_of(c as usize)) != welded {
            return Err(format!("render triangle {i} does not show triangle {i}"));
        }
    }
    let mut uvs = render.uvs();
    let mut colors = render.colors();
    for r in 0..count {
        mix(render.position_of(r));
        let uv = uvs.as_mut().map_or(Some([0.0; 2]), |u| u.next());
        let color = colors.as_mut().map_or(Some([1.0; 4]), |c| c.next());
        let (Some(uv), Some(color)) = (uv, color) else {
            return Err(format!(
                "an accepted render layout's attributes end before render vertex {r}"
            ));
        };
        if !uv.iter().all(|c| c.is_finite()) || !color.iter().all(|c| (0.0..=1.0).contains(c)) {
            return Err(format!(
                "render vertex {r} of an accepted pack: uv {uv:?}, colour {color:?}"
            ));
        }
        uv.iter().chain(&color).for_each(|c| mix(c.to_bits()));
    }
    if render.has_uvs() != render.uvs().is_some() || render.has_colors() != render.colors().is_some() {
        return Err("an accepted render layout's attributes are missing".into());
    }
    Ok(digest)
}

/// [`open_and_play`]'s playing; returns the bits of every frame sampled.
fn play(pack: &Pack, scratch: &mut ScratchBuffer, rng: &mut Rng, frames: usize) -> Result<Vec<u32>, String> {
    let n = pack.vertex_count();
    let (mut out, mut blend) = (vec![[0.0f32; 3]; n], vec![[0.0f32; 3]; n]);
    let mut bits = Vec::new();
    let bound = 3.0 * MAX_MAGNITUDE;
    let check = |points: &[[f32; 3]], reach: f64, what: &str| -> Result<(), String> {
        match points
            .iter()
            .flatten()
            .find(|c| !c.is_finite() || c.abs() as f64 > reach + bound as f64)
        {
            Some(c) => Err(format!("{what}: coordinate {c} (reach {reach})")),
            None => Ok(()),
        }
    };
    for clip in 0..pack.clip_count().min(4) {
        let mut p = ClipPlayer::new(pack, clip).ok_or("clip vanished")?;
        for _ in 0..frames.min(8) {
            if rng.chance(20) {
                p.set_rate(rng.float());
            }
            p.advance(if rng.chance(30) { rng.float() } else { 1.0 / 60.0 });
            p.sample(pack, &mut scratch.get(), &mut out)
                .map_err(|e| format!("clip {clip}: {e}"))?;
            check(&out, 0.0, "clip player")?;
            bits.extend(out.iter().flatten().map(|c| c.to_bits()));
        }
    }
    let motions: Vec<Motion> = pack.motions().take(6).collect();
    for &start in &motions {
        let config = if rng.chance(20) {
            ControllerConfig {
                parameter_smoothing: rng.float(),
                parameter_rate: rng.float(),
                cost_weight: rng.float(),
            }
        } else {
            ControllerConfig::default()
        };
        let mut c = Controller::new(pack, start, config).ok_or("motion vanished")?;
        for _ in 0..frames {
            match rng.below(10) {
                0 => c.set_parameter([rng.float(), rng.float()]),
                1 => c.request(pack, motions[rng.below(motions.len())]),
                2 if rng.chance(10) => c.set_rate(rng.float()),
                _ => {}
            }
            let dt = if rng.chance(10) { rng.float() } else { 1.0 / 60.0 };
            c.advance(pack, dt);
            c.sample(pack, &mut out, &mut blend, &mut scratch.get())
                .map_err(|e| format!("controller: {e}"))?;
            let w = c.world();
            if !(w.translation.iter().all(|t| t.is_finite()) && w.yaw.is_finite()) {
                return Err(format!("controller world root {w:?}"));
            }
            let reach = w.translation.iter().fold(0.0f64, |m, t| m.max(t.abs()));
            check(&out, reach, "controller")?;
            bits.extend(out.iter().flatten().map(|c| c.to_bits()));
        }
    }
    Ok(bits)
}

/// Runs `cases` mutated packs from `seeds`.
pub fn fuzz_packs(seeds: &[Vec<u8>], cases: u64, seed: u64, frames: usize, watchdog: &Watchdog) -> Tally {
    let mut tally = Tally::default();
    for case in 0..cases {
        let mut rng = Rng(seed ^ case.wrapping_mul(0x2545_f491_4f6c_dd1d));
        // The large demo-like seed costs most per case: one case in ten.
        let which = if rng.chance(10) {
            seeds.len() - 1
        } else {
            rng.below(seeds.len() - 1)
        };
        let bytes = mutate_pack(&seeds[which], &mut rng);
        let start = Instant::now();
        watchdog.start(case);
        let result = catch_unwind(AssertUnwindSafe(|| open_and_play(&bytes, &mut rng, frames)));
        watchdog.stop();
        tally.slowest = tally.slowest.max(start.elapsed());
        tally.cases += 1;
        match result {
            Ok(Ok(true)) => tally.accepted += 1,
            Ok(Ok(false)) => tally.rejected += 1,
            Ok(Err(e)) => {
                if e.starts_with("unexplained") {
                    tally.unexplained += 1;
                    tally.rejected += 1;
                } else {
                    tally.non_finite += 1;
                    tally.accepted += 1;
                }
                tally.fail(format!("pack case {case} (seed pack {which}): {e}"));
            }
            Err(p) => {
                tally.panics += 1;
                tally.fail(format!(
                    "pack case {case} (seed pack {which}): panic: {}",
                    panic_text(&*p)
                ));
            }
        }
    }
    tally
}

/// A small source of one kind, as files in a folder, and how to build it.
#[derive(Clone)]
pub enum Source {
    /// A `.gltf` document (JSON with a data URI buffer).
    Gltf(serde_json::Value),
    /// A `.glb` file's bytes.
    Glb(Vec<u8>),
    /// OBJ frames of a sequence.
    Obj(Vec<String>),
    /// A manifest over OBJ frames (the frames, then the manifest text).
    Manifest(Vec<String>, String),
}

/// Seed sources: the synthetic glTF of [`crate::synthetic`], its GLB form, a small OBJ sequence,
/// a manifest with an edit, a space and transitions over OBJ clips, and two meshopt-compressed
/// GLBs from `tests/data`.
pub fn seed_sources() -> Vec<Source> {
    let doc = crate::synthetic::document();
    let glb = glb_of(&doc);
    let obj = |f: usize| {
        let mut s = String::new();
        for k in 0..6 {
            let a = k as f32 * std::f32::consts::FRAC_PI_3 + f as f32 * 0.3;
            s += &format!("v {} {} {}\n", a.cos(), k as f32 * 0.2, a.sin());
        }
        s += "v 0 -0.2 0\nv 0 1.2 0\n";
        for k in 0..6 {
            let n = (k + 1) % 6;
            s += &format!("f {} {} 7\nf {} {} 8\n", k + 1, n + 1, n + 1, k + 1);
        }
        s
    };
    let frames: Vec<String> = (0..6).map(obj).collect();
    let manifest = "[character]\nname = \"fuzz\"\n\n[[clip]]\nname = \"walk\"\nsource = { obj = \"walk/*.obj\" }\nfps = 30\nloop = true\n\n[[clip]]\nname = \"run\"\nsource = { obj = \"walk/*.obj\" }\nfps = 45\nloop = true\n\n[[clip]]\nname = \"wave\"\nsource = { obj = \"walk/*.obj\" }\nfps = 24\n\n[[space]]\nname = \"loco\"\nclips = [\"walk\", \"run\"]\nparameter = \"speed\"\nvalues = [1.0, 2.0]\n\n[transitions]\nwindow = 3\n".to_string();
    let meshopt =
        |name: &str| Source::Glb(std::fs::read(crate::repo_data(name)).expect("tests/data is in the repository"));
    vec![
        Source::Gltf(doc),
        Source::Glb(glb),
        Source::Obj(frames.clone()),
        Source::Manifest(frames, manifest),
        // gltfpack output: meshopt-compressed streams (EXT over float geometry, KHR over
        // quantized attributes), so mutations reach meshoptimizer's decoders.
        meshopt("synthetic.meshopt.glb"),
        meshopt("synthetic.meshopt-khr.glb"),
    ]
}

/// What [`seed_sources`]' entry `i` is, for failure messages.
pub const SEED_KINDS: [&str; 6] = ["gltf", "glb", "obj", "manifest", "meshopt glb", "meshopt-khr glb"];

/// The GLB form of a glTF document whose one buffer is a data URI.
fn glb_of(doc: &serde_json::Value) -> Vec<u8> {
    use base64::Engine as _;
    let mut doc = doc.clone();
    let uri = doc["buffers"][0]["uri"].as_str().unwrap_or("").to_string();
    let mut bin = uri
        .split_once(";base64,")
        .and_then(|(_, p)| base64::engine::general_purpose::STANDARD.decode(p).ok())
        .unwrap_or_default();
    doc["buffers"][0].as_object_mut().map(|b| b.remove("uri"));
    let mut json = serde_json::to_vec(&doc).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(&json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(&bin);
    out
}

/// A hostile JSON value.
fn hostile_json(rng: &mut Rng) -> serde_json::Value {
    use serde_json::json;
    match rng.below(12) {
        0 => json!(-1),
        1 => json!(0),
        2 => json!(1e9),
        3 => json!(u32::MAX),
        4 => json!(rng.below(8)),
        5 => json!(null),
        6 => json!("x"),
        7 => json!([]),
        8 => json!({}),
        9 => json!(1e300),
        10 => json!(-0.5),
        _ => {
            let f = rng.float();
            json!(if f.is_finite() { f } else { 2.5 })
        }
    }
}

/// Replaces a random leaf (or a whole subtree) of `v`.
fn mutate_json(v: &mut serde_json::Value, rng: &mut Rng, depth: usize) {
    use serde_json::Value;
    let replace = depth > 0 && rng.chance(20);
    match v {
        _ if replace => *v = hostile_json(rng),
        Value::Object(map) if !map.is_empty() => {
            let keys: Vec<String> = map.keys().cloned().collect();
            let key = &keys[rng.below(keys.len())];
            if rng.chance(5) {
                map.remove(key);
            } else {
                mutate_json(map.get_mut(key).unwrap(), rng, depth + 1);
            }
        }
        Value::Array(items) if !items.is_empty() => {
            let i = rng.below(items.len());
            match rng.below(10) {
                0 => {
                    items.remove(i);
                }
                1 => {
                    let copy = items[i].clone();
                    items.push(copy);
                }
                _ => mutate_json(&mut items[i], rng, depth + 1),
            }
        }
        Value::String(s) if s.starts_with("data:") => {
            // Damage the buffer's bytes rather than its encoding, mostly.
            use base64::Engine as _;
            let engine = base64::engine::general_purpose::STANDARD;
            if let Some((head, payload)) = s.split_once(";base64,") {
                let mut bin = engine.decode(payload).unwrap_or_default();
                mutate_bytes(&mut bin, rng);
                *s = format!("{head};base64,{}", engine.encode(&bin));
            }
        }
        _ => *v = hostile_json(rng),
    }
}

/// Overwrites a few bytes or 4-byte words of `bytes` with hostile values.
fn mutate_bytes(bytes: &mut Vec<u8>, rng: &mut Rng) {
    for _ in 0..1 + rng.below(4) {
        if bytes.len() < 4 {
            return;
        }
        let at = rng.below(bytes.len() - 3);
        match rng.below(4) {
            0 => bytes[at..at + 4].copy_from_slice(&rng.float().to_le_bytes()),
            1 => bytes[at..at + 4].copy_from_slice(&rng.word().to_le_bytes()),
            2 => bytes[at] ^= 1 << rng.below(8),
            _ => {
                let keep = rng.below(bytes.len());
                bytes.truncate(keep);
            }
        }
    }
}

/// A hostile OBJ line.
fn hostile_obj_line(rng: &mut Rng) -> String {
    let f = |rng: &mut Rng| rng.float();
    let i = |rng: &mut Rng| (rng.word() as i64 - if rng.chance(30) { 1 << 31 } else { 0 }).to_string();
    match rng.below(8) {
        0 => format!("v {} {} {}", f(rng), f(rng), f(rng)),
        1 => format!("f {} {} {}", i(rng), i(rng), i(rng)),
        2 => format!("f {}/{} {}//{} {}", i(rng), i(rng), i(rng), i(rng), i(rng)),
        3 => format!("vt {} {}", f(rng), f(rng)),
        4 => "f 1 2".into(),
        5 => "v 1 2".into(),
        6 => "\u{0}\u{ff}garbage".into(),
        _ => format!("f {} {} {} {}", i(rng), i(rng), i(rng), i(rng)),
    }
}

fn mutate_obj(text: &mut String, rng: &mut Rng) {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(lines.len() + 1);
        match rng.below(3) {
            0 if at < lines.len() => {
                lines.remove(at);
            }
            1 if at < lines.len() => lines[at] = hostile_obj_line(rng),
            _ => lines.insert(at, hostile_obj_line(rng)),
        }
    }
    *text = lines.join("\n");
}

/// A hostile TOML value for a manifest key.
fn hostile_toml(rng: &mut Rng) -> String {
    const VALUES: [&str; 18] = [
        "-1",
        "0",
        "1e9",
        "1e38",
        "nan",
        "inf",
        "-inf",
        "100000",
        "4294967296",
        "\"\"",
        "\"../../etc/passwd\"",
        "\"/etc/passwd\"",
        "[]",
        "[1.0]",
        "[2.0, 1.0]",
        "true",
        "0.5",
        "\"walk\"",
    ];
    VALUES[rng.below(VALUES.len())].to_string()
}

fn mutate_manifest(text: &mut String, rng: &mut Rng) {
    const KEYS: [&str; 14] = [
        "fps",
        "looping",
        "window",
        "values",
        "clips",
        "source",
        "name",
        "candidates",
        "seamless_below",
        "seamless_frames",
        "tolerance",
        "frames",
        "vertices",
        "parameter",
    ];
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    for _ in 0..1 + rng.below(3) {
        let at = rng.below(lines.len() + 1);
        match rng.below(4) {
            0 if at < lines.len() => {
                lines.remove(at);
            }
            1 if at < lines.len() && lines[at].contains('=') => {
                let key = lines[at].split('=').next().unwrap_or("").trim().to_string();
                lines[at] = format!("{key} = {}", hostile_toml(rng));
            }
            2 => {
                let section = ["[limits]", "[transitions]", "[character]", "[[edit]]"][rng.below(4)];
                lines.insert(at, section.into());
            }
            _ => lines.insert(at, format!("{} = {}", KEYS[rng.below(KEYS.len())], hostile_toml(rng))),
        }
    }
    *text = lines.join("\n");
}

/// Builds `source` written into `dir`: imports glTF/GLB/OBJ, or builds a manifest's pack (which
/// is then opened and played). `Ok(true)` if it built, `Ok(false)` if refused with a message.
pub fn build_source(source: &Source, dir: &Path, rng: &mut Rng) -> Result<bool, String> {
    use surfpack_offline::import::gltf::{load, GltfOptions};
    let refused = |e: surfpack_offline::Error| {
        let text = e.to_string();
        if std::env::var_os("SURFPACK_FUZZ_VERBOSE").is_some() {
            eprintln!("refused: {text}");
        }
        if text.trim().is_empty() {
            Err("an empty error message".to_string())
        } else {
            Ok(false)
        }
    };
    match source {
        Source::Gltf(doc) => {
            let path = dir.join("case.gltf");
            std::fs::write(&path, serde_json::to_vec(doc).unwrap()).unwrap();
            rig_from_skin(&path)?;
            match load(&path, &GltfOptions::default()) {
                Ok(c) => surfpack_offline::build::pipeline::check_finite(&c).map_or_else(refused, |_| Ok(true)),
                Err(e) => refused(e),
            }
        }
        Source::Glb(bytes) => {
            let path = dir.join("case.glb");
            std::fs::write(&path, bytes).unwrap();
            rig_from_skin(&path)?;
            match load(&path, &GltfOptions::default()) {
                Ok(c) => surfpack_offline::build::pipeline::check_finite(&c).map_or_else(refused, |_| Ok(true)),
                Err(e) => refused(e),
            }
        }
        Source::Obj(frames) => {
            let folder = dir.join("walk");
            write_frames(&folder, frames);
            match surfpack_offline::import::obj::load_sequence(&folder, "walk", 30.0, true) {
                Ok(_) => Ok(true),
                Err(e) => refused(e),
            }
        }
        Source::Manifest(frames, text) => {
            write_frames(&dir.join("walk"), frames);
            let manifest = match surfpack_offline::build::manifest::Manifest::parse(text, dir) {
                Ok(m) => m,
                Err(e) => return refused(e),
            };
            let out = dir.join("fuzz.pack");
            match surfpack_offline::build::build_manifest(&manifest, &out, &surfpack_offline::progress::Silent) {
                Ok(_) => {
                    let bytes = std::fs::read(&out).map_err(|e| e.to_string())?;
                    match open_and_play(&bytes, rng, 20) {
                        Ok(true) => Ok(true),
                        Ok(false) => Err("the builder wrote a pack that does not open".into()),
                        Err(e) => Err(e),
                    }
                }
                Err(e) => refused(e),
            }
        }
    }
}

fn write_frames(folder: &Path, frames: &[String]) {
    let _ = std::fs::remove_dir_all(folder);
    std::fs::create_dir_all(folder).unwrap();
    for (i, f) in frames.iter().enumerate() {
        std::fs::write(folder.join(format!("frame_{i:03}.obj")), f).unwrap();
    }
}

/// A mutated copy of `source`.
/// The rig path of `[rig] skeleton = { gltf }` with `weights = "gltf"` on a (mutated) glTF file:
/// its skin read, a skeleton made of it, its weights carried onto its own bind-pose mesh. Refusals
/// must say something; a panic is caught by the caller.
fn rig_from_skin(path: &Path) -> Result<(), String> {
    use surfpack_offline::rig::{gltf_weights::weights_by_position, RigSkeleton};
    let said = |text: String| {
        if text.trim().is_empty() {
            Err("an empty error message".to_string())
        } else {
            Ok(())
        }
    };
    let skin = match surfpack_offline::import::gltf::load_skin(path, None) {
        Ok(skin) => skin,
        Err(e) => return said(e.to_string()),
    };
    if let Err(e) = RigSkeleton::from_gltf_skin(&skin, 1.0) {
        return said(e.to_string());
    }
    match weights_by_position(&skin.positions, &skin.positions, &skin.influences) {
        Ok(_) => Ok(()),
        Err(e) => said(e.to_string()),
    }
}

pub fn mutate_source(source: &Source, rng: &mut Rng) -> Source {
    let mut s = source.clone();
    match &mut s {
        Source::Gltf(doc) => {
            for _ in 0..1 + rng.below(3) {
                mutate_json(doc, rng, 0);
            }
        }
        Source::Glb(bytes) => {
            if rng.chance(50) {
                // Inside the JSON chunk (keeping its length) or the BIN chunk.
                mutate_bytes(bytes, rng);
            } else {
                let at = 20 + rng.below(bytes.len().saturating_sub(24));
                let v = rng.word().to_le_bytes();
                let end = (at + 4).min(bytes.len());
                bytes[at..end].copy_from_slice(&v[..end - at]);
            }
        }
        Source::Obj(frames) => {
            let f = rng.below(frames.len());
            if rng.chance(10) {
                frames.truncate(f);
            } else {
                mutate_obj(&mut frames[f], rng);
            }
        }
        Source::Manifest(frames, text) => {
            if rng.chance(25) {
                let f = rng.below(frames.len());
                mutate_obj(&mut frames[f], rng);
            } else {
                mutate_manifest(text, rng);
            }
        }
    }
    s
}

/// Runs `cases` mutated sources in a temporary folder.
pub fn fuzz_sources(cases: u64, seed: u64, watchdog: &Watchdog) -> Tally {
    let seeds = seed_sources();
    let mut tally = Tally::default();
    let dir = tempfile::tempdir().expect("temporary folder");
    for case in 0..cases {
        let mut rng = Rng(seed ^ case.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x5eed);
        let which = rng.below(seeds.len());
        let source = mutate_source(&seeds[which], &mut rng);
        let start = Instant::now();
        watchdog.start(case);
        let result = catch_unwind(AssertUnwindSafe(|| build_source(&source, dir.path(), &mut rng)));
        watchdog.stop();
        tally.slowest = tally.slowest.max(start.elapsed());
        tally.cases += 1;
        let kind = SEED_KINDS[which];
        match result {
            Ok(Ok(true)) => tally.accepted += 1,
            Ok(Ok(false)) => tally.rejected += 1,
            Ok(Err(e)) => {
                tally.non_finite += 1;
                tally.fail(format!("source case {case} ({kind}): {e}"));
            }
            Err(p) => {
                tally.panics += 1;
                tally.fail(format!("source case {case} ({kind}): panic: {}", panic_text(&*p)));
            }
        }
    }
    tally
}
