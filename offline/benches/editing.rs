//! Editing speed against the paper's Table I and section III-C3, on the synthetic limb and the
//! synthetic performer at about 2,900, 5,600 and 8,400 vertices with Table I-like constraint
//! counts (250, 1,500, 6,753):
//! factorisation, time per edit once factored, a whole key-frame edit, and propagation over a
//! 17-frame window (T_k = 8) with the three methods.
//!
//! `cargo bench -p surfpack-offline --bench editing` (criterion figures, then a summary table
//! beside the paper's numbers). `-- --quick-summary` prints only the table.

use std::hint::black_box;
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::Criterion;
use glam::DVec3;
use surfpack_offline::edit::basis::{BasisCache, LearnedBasis};
use surfpack_offline::edit::laplacian_edit::{Constraints, LaplacianEditor, SharedAnalysis};
use surfpack_offline::edit::learned_edit::LearnedEditor;
use surfpack_offline::edit::propagate::Propagation;
use surfpack_offline::edit::sequence_edit::{edit_sequence, key_constraints, EditSettings, HandleMotion, KeyEdit};
use surfpack_offline::fixtures::limb::{self, LimbSpec};
use surfpack_offline::geometry::laplacian::to_dvec3;
use surfpack_offline::geometry::measures::vertex_error;
use surfpack_offline::performer::{CaptureOptions, Motion, Performer};
use surfpack_offline::Character;

/// (vertices, constraints, the paper's seconds per key-frame edit at that size).
const SIZES: [(usize, usize, f64); 3] = [(2_900, 250, 0.64), (5_600, 1_500, 1.19), (8_400, 6_753, 1.60)];
/// The paper's propagation times (horse, 8,431 vertices): linear, nonlinear, constraint.
const PAPER_PROPAGATION: [f64; 3] = [1.601, 5.567, 13.926];
const WINDOW: usize = 8;

struct Scenario {
    label: String,
    character: Character,
    key: KeyEdit,
    /// The captured frame the handle targets come from.
    goal: usize,
}

/// Flex frame 0 with the forearm dragged to its pose at frame 12 (a 108 degree elbow); fixed
/// rings from the shoulder and handle rings from the hand, about `constraints` vertices.
fn scenario(vertices: usize, constraints: usize) -> Scenario {
    let spec = LimbSpec::with_vertex_count(vertices, 24);
    let character = limb::limb_character(&spec);
    let share = (constraints as f64 / spec.vertex_count() as f64).min(0.9) / 2.0;
    let fixed = limb::ring_vertices(&spec, 0.0, share);
    let handles = limb::ring_vertices(&spec, 1.0 - share, 1.0);
    let label = format!("{} v / {} c", spec.vertex_count(), fixed.len() + handles.len());
    edit_toward(label, character, fixed, handles, 12)
}

/// Frame 0 of the first clip edited toward frame `goal`: `handles` go to their positions there.
fn edit_toward(label: String, character: Character, fixed: Vec<usize>, handles: Vec<usize>, goal: usize) -> Scenario {
    let goal_frame = &character.sequences[0].frames[goal];
    let targets = handles
        .iter()
        .map(|&v| DVec3::from(goal_frame[v].map(|x| x as f64)))
        .collect();
    let key = KeyEdit {
        frame: 0,
        window: WINDOW,
        fixed,
        handles,
        motion: HandleMotion::Targets(targets),
    };
    Scenario {
        label,
        character,
        key,
        goal,
    }
}

/// The synthetic performer at about `vertices` vertices with a walk and a run; walk frame 0 is
/// edited toward walk frame 8 (the arms swing the other way): fixed, the lowest vertices (feet);
/// handles, the vertices nearest the right hand; together about `constraints` vertices, their
/// targets taken from frame 8, as in Table I's real-data edits.
fn performer_scenario(vertices: usize, constraints: usize) -> Scenario {
    let performer = Performer::new(vertices).expect("performer builds");
    let options = CaptureOptions::default();
    let walk = performer.capture("walk", &Motion::Gait { speed: 1.4 }, &options);
    let run = performer.capture("run", &Motion::Gait { speed: 3.0 }, &options);
    let character = performer.character("performer", vec![walk, run]);
    let key_frame = &character.sequences[0].frames[0];
    let n = character.vertex_count;
    let mut by_height: Vec<usize> = (0..n).collect();
    by_height.sort_by(|&a, &b| key_frame[a][1].total_cmp(&key_frame[b][1]));
    let hand = (0..n)
        .max_by(|&a, &b| key_frame[a][0].total_cmp(&key_frame[b][0]))
        .unwrap();
    let mut by_hand: Vec<usize> = (0..n).collect();
    let d = |v: usize| {
        (0..3)
            .map(|i| (key_frame[v][i] - key_frame[hand][i]).powi(2))
            .sum::<f32>()
    };
    by_hand.sort_by(|&a, &b| d(a).total_cmp(&d(b)));
    let handles: Vec<usize> = by_hand[..constraints / 2].to_vec();
    let fixed: Vec<usize> = by_height
        .iter()
        .copied()
        .filter(|v| !handles.contains(v))
        .take(constraints - handles.len())
        .collect();
    let label = format!("performer {n} v / {} c", fixed.len() + handles.len());
    edit_toward(label, character, fixed, handles, 8)
}

fn basis(s: &Scenario) -> Arc<LearnedBasis> {
    BasisCache::new(0.95).get(&s.character, 0, s.key.frame).unwrap()
}

/// The learned editor of the key frame; `analysis` carries the per-topology symbolic work.
fn editor(s: &Scenario, basis: &Arc<LearnedBasis>, analysis: &mut SharedAnalysis) -> (LearnedEditor, Vec<DVec3>) {
    let positions = to_dvec3(&s.character.sequences[0].frames[s.key.frame]);
    let settings = EditSettings::default();
    let (constraints, targets): (Constraints, Vec<DVec3>) = key_constraints(&s.key, &positions, &settings).unwrap();
    let editor = LearnedEditor::new_shared(
        &positions,
        &s.character.triangles,
        basis.clone(),
        &constraints,
        analysis,
    );
    (editor.unwrap(), targets)
}

/// A cache holding the bases of every frame of the window (the paper precomputes them offline).
fn window_cache(s: &Scenario) -> BasisCache {
    let mut cache = BasisCache::new(0.95);
    let frames = s.character.sequences[0].frames.len();
    for d in 0..=2 * WINDOW {
        cache
            .get(&s.character, 0, (s.key.frame + frames + d - WINDOW) % frames)
            .unwrap();
    }
    cache
}

fn propagate(s: &Scenario, method: Propagation, cache: &mut BasisCache) -> Vec<Vec<[f32; 3]>> {
    let settings = EditSettings {
        propagation: method,
        ..EditSettings::default()
    };
    edit_sequence(&s.character, 0, std::slice::from_ref(&s.key), &settings, cache).unwrap()
}

/// CPU time of the calling thread, seconds. On a shared machine wall time includes waiting for
/// a core; the summary reports both.
fn thread_cpu_time() -> f64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec into the pointer it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

/// Median (wall, thread CPU) seconds of `runs` calls.
fn median(runs: usize, mut f: impl FnMut()) -> (f64, f64) {
    let mut wall = Vec::with_capacity(runs);
    let mut cpu = Vec::with_capacity(runs);
    for _ in 0..runs {
        let (start, start_cpu) = (Instant::now(), thread_cpu_time());
        f();
        cpu.push(thread_cpu_time() - start_cpu);
        wall.push(start.elapsed().as_secs_f64());
    }
    wall.sort_by(f64::total_cmp);
    cpu.sort_by(f64::total_cmp);
    (wall[runs / 2], cpu[runs / 2])
}

fn analysis(s: &Scenario) -> SharedAnalysis {
    SharedAnalysis::new(&s.character.triangles, s.character.vertex_count)
}

fn criterion_benches(c: &mut Criterion, scenarios: &[Scenario]) {
    let mut group = c.benchmark_group("editing");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    for s in scenarios {
        let b = basis(s);
        group.bench_function(format!("{}/factorise", s.label), |bench| {
            bench.iter(|| black_box(editor(s, &b, &mut analysis(s))))
        });
        let mut warm = analysis(s);
        let (ed, targets) = editor(s, &b, &mut warm);
        group.bench_function(format!("{}/factorise, topology analysed", s.label), |bench| {
            bench.iter(|| black_box(editor(s, &b, &mut warm)))
        });
        group.bench_function(format!("{}/edit once factored", s.label), |bench| {
            bench.iter(|| black_box(ed.solve(&targets).unwrap()))
        });
        let mut cache = window_cache(s);
        for method in [Propagation::Linear, Propagation::Nonlinear, Propagation::Constraint] {
            group.bench_function(format!("{}/propagate {method:?}", s.label), |bench| {
                bench.iter(|| black_box(propagate(s, method, &mut cache)))
            });
        }
    }
    group.finish();
}

fn summary(scenarios: &[Scenario]) {
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "\nsummary: median thread CPU time [wall time]; load average {}",
        load.split(' ').next().unwrap_or("?")
    );
    println!(
        "paper: Tejera et al. 2013, Table I (per key-frame edit) and section III-C3 (propagation, 8,431 vertices)"
    );
    let ms = |(wall, cpu): (f64, f64)| format!("{:.2} [{:.2}] ms", cpu * 1e3, wall * 1e3);
    for (s, &(_, _, paper_edit)) in scenarios.iter().zip(SIZES.iter().chain(&SIZES)) {
        let b = basis(s);
        let basis_time = median(3, || drop(black_box(basis(s))));
        let factorise = median(5, || drop(black_box(editor(s, &b, &mut analysis(s)))));
        let mut warm = analysis(s);
        let (ed, targets) = editor(s, &b, &mut warm);
        let refactorise = median(5, || drop(black_box(editor(s, &b, &mut warm))));
        let edit = median(21, || drop(black_box(ed.solve(&targets).unwrap())));
        let key_edit = (factorise.0 + edit.0, factorise.1 + edit.1);
        println!("{}:", s.label);
        println!(
            "  basis (one reference frame, {} example frames, {} components): {}",
            b.example_count,
            b.len(),
            ms(basis_time)
        );
        let goal = to_dvec3(&s.character.sequences[0].frames[s.goal]);
        let settings = EditSettings::default();
        let key_positions = to_dvec3(&s.character.sequences[0].frames[s.key.frame]);
        let (constraints, _) = key_constraints(&s.key, &key_positions, &settings).unwrap();
        // Every constrained vertex (fixed ones too) at its position in the goal frame.
        let targets: Vec<DVec3> = constraints.vertices.iter().map(|&v| goal[v]).collect();
        let (_, learned_rms) = vertex_error(&editor(s, &b, &mut analysis(s)).0.solve(&targets).unwrap(), &goal);
        let plain = LaplacianEditor::new(&key_positions, &s.character.triangles, &constraints).unwrap();
        let (_, plain_rms) = vertex_error(&plain.solve(&targets).unwrap(), &goal);
        println!(
            "  reconstruction of frame {} from the constrained vertices' positions there, rms / bbox diagonal: learned {learned_rms:.4}, plain Laplacian {plain_rms:.4}",
            s.goal
        );
        println!(
            "  factorise (L, L^2 + Wc^2, Cholesky, S^-1 B, capacitance): {}",
            ms(factorise)
        );
        println!(
            "  factorise again, topology analysed (another edit or frame): {}",
            ms(refactorise)
        );
        println!("  edit once factored: {}", ms(edit));
        println!(
            "  key-frame edit (factorise + edit): {}, paper {paper_edit:.2} s: {:.0}x faster (CPU time) [{:.0}x wall]",
            ms(key_edit),
            paper_edit / key_edit.1,
            paper_edit / key_edit.0
        );
        let mut cache = window_cache(s);
        for (method, paper) in [Propagation::Linear, Propagation::Nonlinear, Propagation::Constraint]
            .into_iter()
            .zip(PAPER_PROPAGATION)
        {
            let t = median(3, || drop(black_box(propagate(s, method, &mut cache))));
            println!(
                "  propagation {method:?}, key edit + 17-frame window: {}, paper {paper:.3} s: {:.0}x [{:.0}x wall]",
                ms(t),
                paper / t.1,
                paper / t.0
            );
        }
    }
}

fn main() {
    if std::env::var_os("EDIT_BENCH_PAR").is_none() {
        faer::set_global_parallelism(faer::Par::Seq);
    }
    let mut scenarios: Vec<Scenario> = SIZES.iter().map(|&(v, c, _)| scenario(v, c)).collect();
    scenarios.extend(SIZES.iter().map(|&(v, c, _)| performer_scenario(v, c)));
    let quick = std::env::args().any(|a| a == "--quick-summary");
    if !quick {
        let mut c = Criterion::default().configure_from_args();
        criterion_benches(&mut c, &scenarios);
        c.final_summary();
    }
    summary(&scenarios);
}
