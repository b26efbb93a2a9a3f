//! Structured mutations of the shipped scenarios (docs/fuzzing.md): raw byte
//! mutation of TOML mostly makes syntax errors, so this target builds its inputs
//! from a shipped scenario, numeric fields set to extreme or arbitrary values,
//! wall points moved and robots added, and sends the result through the same
//! oracle as `scenario_pipeline`. On a violation it prints the input in the
//! `scenario_pipeline` format (a scenario with `#set` lines) before it panics, and
//! with `WALLFOLLOW_FUZZ_SHOW=1` it prints every input (to see what a crash
//! artifact was), so every finding can be replayed and kept as a regression file.
#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use std::fmt::Write;
use std::sync::OnceLock;
use wallfollow_experiment::check::{EXTREMES, FUZZ_STEPS, check_input, numeric_paths};

/// The shipped scenarios (the seed corpus of `scenario_pipeline`).
const BASES: &[&str] = &[
    include_str!("../../scenarios/paper-fig4.toml"),
    include_str!("../../scenarios/paper-fig5.toml"),
    include_str!("../../scenarios/convoy-10.toml"),
    include_str!("../../scenarios/ir-leader.toml"),
    include_str!("../../scenarios/arenas/acute-37.toml"),
    include_str!("../../scenarios/arenas/acute-45.toml"),
    include_str!("../../scenarios/arenas/curved-room.toml"),
    include_str!("../../scenarios/arenas/pillars.toml"),
    include_str!("../../scenarios/arenas/thin-wall.toml"),
];

/// Each base's numeric `--set` paths.
fn paths() -> &'static [Vec<String>] {
    static PATHS: OnceLock<Vec<Vec<String>>> = OnceLock::new();
    PATHS.get_or_init(|| BASES.iter().map(|b| numeric_paths(b)).collect())
}

#[derive(Debug, Arbitrary)]
enum Num {
    /// One of [`EXTREMES`].
    Extreme(u8),
    /// Any float (written with Rust's shortest round-trip form; NaN and
    /// infinities as TOML's `nan` and `inf`).
    Float(f64),
    /// Any integer.
    Int(i64),
    /// A value of an everyday size, times a power of ten.
    Scaled(i8, i8),
}

impl Num {
    fn toml(&self) -> String {
        match *self {
            Num::Extreme(i) => EXTREMES[i as usize % EXTREMES.len()].to_owned(),
            Num::Float(v) => float(v),
            Num::Int(v) => v.to_string(),
            Num::Scaled(m, e) => float(f64::from(m) / 16.0 * 10f64.powi(i32::from(e) / 4)),
        }
    }
}

fn float(v: f64) -> String {
    if v.is_nan() {
        "nan".to_owned()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".to_owned() } else { "-inf".to_owned() }
    } else {
        format!("{v:?}")
    }
}

#[derive(Debug, Arbitrary)]
enum Edit {
    /// Sets one of the base's numeric fields.
    Field(u16, Num),
    /// Moves point `point` of wall `wall`.
    Point(u8, u8, Num, Num),
    /// Adds a robot at `[x, y, theta]`; `kind` picks its controller, `target` whom
    /// it tracks.
    Robot { x: Num, y: Num, theta: Num, kind: u8, target: u8 },
    /// Adds a wall through 2 to 9 points (closed or not).
    Wall(Vec<(Num, Num)>, bool),
}

#[derive(Debug, Arbitrary)]
struct Input {
    base: u8,
    edits: Vec<Edit>,
}

/// The input as scenario text with `#set` lines.
fn render(input: &Input) -> String {
    let b = input.base as usize % BASES.len();
    let mut text = BASES[b].to_owned();
    let paths = &paths()[b];
    let mut added = 0usize;
    for edit in input.edits.iter().take(16) {
        match edit {
            Edit::Field(i, v) => {
                let p = &paths[*i as usize % paths.len()];
                let _ = writeln!(text, "#set {p}={}", v.toml());
            }
            Edit::Point(w, p, x, y) => {
                let _ = writeln!(
                    text,
                    "#set arena.walls.{}.points.{}=[{}, {}]",
                    w % 4,
                    p % 16,
                    x.toml(),
                    y.toml()
                );
            }
            Edit::Robot { x, y, theta, kind, target } => {
                let names: Vec<&str> = text
                    .lines()
                    .filter_map(|l| l.strip_prefix("name = \"")?.strip_suffix('"'))
                    .skip(1) // the scenario's own name
                    .collect();
                let target = names.get(*target as usize % names.len().max(1)).copied().unwrap_or("leader");
                let table = match kind % 3 {
                    0 => String::new(),
                    1 => format!("\n[robots.track]\ntarget = \"{target}\"\n"),
                    _ => String::new(),
                };
                let controller = ["wall_follow", "track", "braitenberg"][*kind as usize % 3];
                // robots come after every top-level table in the shipped files, so
                // an appended [[robots]] entry is one more robot
                let _ = write!(
                    text,
                    "\n[[robots]]\nname = \"fz{added}\"\npose = [{}, {}, {}]\ncontroller = \"{controller}\"\n{table}",
                    x.toml(),
                    y.toml(),
                    theta.toml()
                );
                added += 1;
            }
            Edit::Wall(points, closed) => {
                let pts: Vec<String> =
                    points.iter().take(9).map(|(x, y)| format!("[{}, {}]", x.toml(), y.toml())).collect();
                let _ = write!(text, "\n[[arena.walls]]\npoints = [{}]\nclosed = {closed}\n", pts.join(", "));
            }
        }
    }
    text
}

fuzz_target!(|input: Input| {
    let text = render(&input);
    // libfuzzer-sys aborts on a panic before anything could catch it, so the
    // input is shown up front when asked for (replaying a crash, docs/fuzzing.md)
    if std::env::var_os("WALLFOLLOW_FUZZ_SHOW").is_some() {
        eprintln!("---- input (scenario_pipeline format) ----\n{text}---- end ----");
    }
    if let Err(v) = check_input(&text, FUZZ_STEPS) {
        eprintln!("---- input (scenario_pipeline format) ----\n{text}---- end ----");
        panic!("oracle violated: {v}");
    }
});
