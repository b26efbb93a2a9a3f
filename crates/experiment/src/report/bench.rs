//! The swarm benchmark of ../shared/guide/benchmark.md: N e-pucks on a grid in a
//! square arena, each reading its 8 IR sensors and running the Braitenberg
//! controller, through the same simulator path as `wallfollow run` (sensors,
//! contacts, exact kinematics), with no logging.

use crate::report::kernel::{KernelFeatures, run_kernel};
use serde::{Deserialize, Serialize};
use std::time::Instant;
use wallfollow_control::{Braitenberg, BraitenbergParams};
use wallfollow_sim::{
    BodyParams, BoxedController, IrParams, Pose, RabParams, RabReception, RobotSpec, SimError, Simulation,
    Vec2, WallSpec, WorldSpec,
};

/// Grid spacing of the layout, m (benchmark.md).
pub const SPACING_M: f64 = 0.25;
/// Control step of the workload, s (benchmark.md).
pub const DT_S: f64 = 0.1;

/// SplitMix64, the generator benchmark.md seeds the headings with.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator with the given state.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next output.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// The benchmark layout for `n` robots: arena side (m) and poses.
/// k = ceil(sqrt(n)), side = 0.25 k + 0.25, robot i at ((i mod k) + 1) 0.25,
/// (floor(i / k) + 1) 0.25, heading (z_i >> 11) 2^-53 2 pi (benchmark.md).
pub fn layout(n: usize) -> (f64, Vec<Pose>) {
    let k = (n as f64).sqrt().ceil().max(1.0) as usize;
    let side = SPACING_M * k as f64 + SPACING_M;
    let mut rng = SplitMix64::new(42);
    let poses = (0..n)
        .map(|i| {
            let z = rng.next_u64();
            let heading = (z >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * 2.0 * std::f64::consts::PI;
            Pose::new(((i % k) + 1) as f64 * SPACING_M, ((i / k) + 1) as f64 * SPACING_M, heading)
        })
        .collect();
    (side, poses)
}

/// The benchmark world: `n` robots, 4 walls, IR only unless `rab` is set (then every
/// robot emits and receives, reflections on).
pub fn world(n: usize, rab: bool, seed: u64) -> WorldSpec {
    world_with(n, rab, seed, RabReception::Ideal)
}

/// [`world`] with the range & bearing reception model `reception`.
pub fn world_with(n: usize, rab: bool, seed: u64, reception: RabReception) -> WorldSpec {
    let (side, poses) = layout(n);
    let corners = [Vec2::new(0.0, 0.0), Vec2::new(side, 0.0), Vec2::new(side, side), Vec2::new(0.0, side)];
    WorldSpec {
        walls: vec![WallSpec { points: corners.to_vec(), closed: true }],
        robots: poses
            .into_iter()
            .enumerate()
            .map(|(i, pose)| RobotSpec {
                name: format!("r{i}"),
                pose,
                body: BodyParams::default(),
                motor_gain: [1.0, 1.0],
                latency_s: 0.0,
            })
            .collect(),
        dt_s: DT_S,
        seed,
        ir: IrParams::default(),
        rab: RabParams { enabled: rab, reception, ..RabParams::default() },
    }
}

/// The benchmark's controllers.
pub fn controllers(n: usize) -> Vec<BoxedController> {
    (0..n).map(|_| Box::new(Braitenberg::new(BraitenbergParams::default())) as BoxedController).collect()
}

/// Peak resident memory of this process, bytes (Linux `VmHWM`; 0 elsewhere).
pub fn peak_rss_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map_or(0, |kb| kb * 1024)
}

/// What one swarm benchmark run measured: the JSON line `wallfollow bench swarm`
/// prints (its keys in this order, alphabetical) and `wallfollow report performance`
/// reads back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwarmReport {
    /// Whether the range & bearing board reception model was used (`--reception
    /// board`; false: the ideal model).
    pub board: bool,
    /// How much of a signal a robot body reflects (with `rab`; `--body-reflectivity`,
    /// default [`RabParams::default`]'s).
    pub body_reflectivity: f64,
    /// Contacts summed over the robots (bumps into walls or bodies).
    pub contacts: u64,
    /// The minimal kernel that ran instead of the simulator (`--kernel`: `rays`,
    /// plus `+noise`, `+contacts` with `--kernel-with`; see
    /// [`crate::report::kernel`]), `null` for the simulator.
    pub kernel: Option<String>,
    /// Range & bearing detections a robot receives per step (0 without `rab`).
    pub messages_per_robot_step: f64,
    /// Wall time per robot-step, ns.
    pub ns_per_robot_step: f64,
    /// Whether robots receive their own signal returned by walls and bodies (with
    /// `rab`; off with `--no-own-returns`).
    pub own_returns: bool,
    /// Peak resident memory of the process, bytes (0 where unknown).
    pub peak_rss_bytes: u64,
    /// Whether every robot emitted and received range & bearing messages.
    pub rab: bool,
    /// Whether reflected copies of other robots' messages are received (with `rab`;
    /// off with `--no-reflections`).
    pub reflections: bool,
    /// Robot-steps simulated per wall-clock second.
    pub robot_steps_per_s: f64,
    /// Robots.
    pub robots: usize,
    /// Real-time factor: simulated seconds per wall-clock second.
    pub rtf: f64,
    /// Simulated time, s (`steps` × 0.1 s).
    pub sim_seconds: f64,
    /// Control steps simulated.
    pub steps: u64,
    /// Threads for sensing and control.
    pub threads: usize,
    /// Wall time of the simulation (world built, all steps), s.
    pub wall_s: f64,
}

/// What a swarm benchmark run simulates beyond its size, time and threads: the
/// range & bearing medium's paths (to measure each kind's cost by switching one
/// off) or, instead of the simulator, the minimal kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwarmOptions {
    /// Every robot emits and receives range & bearing messages.
    pub rab: bool,
    /// The board reception model (default parameters) instead of the ideal one.
    pub board: bool,
    /// Reflected copies of other robots' messages ([`RabParams::reflections`]).
    pub reflections: bool,
    /// Robots' own returns ([`RabParams::own_returns`]).
    pub own_returns: bool,
    /// [`RabParams::body_reflectivity`], 0-1.
    pub body_reflectivity: f64,
    /// Run the minimal kernel with these features instead of the simulator.
    pub kernel: Option<KernelFeatures>,
}

impl Default for SwarmOptions {
    /// IR only, through the simulator; the medium's defaults if `rab` is set.
    fn default() -> Self {
        let d = RabParams::default();
        SwarmOptions {
            rab: false,
            board: false,
            reflections: d.reflections,
            own_returns: d.own_returns,
            body_reflectivity: d.body_reflectivity,
            kernel: None,
        }
    }
}

/// Runs the workload: `n` robots for `sim_seconds` simulated seconds on `threads`
/// threads, with range & bearing if `rab`.
pub fn swarm(n: usize, sim_seconds: f64, threads: usize, rab: bool) -> Result<SwarmReport, SimError> {
    swarm_with(n, sim_seconds, threads, rab, false)
}

/// [`swarm`] with the board reception model (default parameters) if `board`, else
/// the ideal one.
pub fn swarm_with(
    n: usize,
    sim_seconds: f64,
    threads: usize,
    rab: bool,
    board: bool,
) -> Result<SwarmReport, SimError> {
    swarm_opts(n, sim_seconds, threads, &SwarmOptions { rab, board, ..SwarmOptions::default() })
}

/// [`swarm`] with everything [`SwarmOptions`] sets (`threads` is ignored by the
/// kernel, which runs on this thread).
pub fn swarm_opts(
    n: usize,
    sim_seconds: f64,
    threads: usize,
    opts: &SwarmOptions,
) -> Result<SwarmReport, SimError> {
    let steps = (sim_seconds / DT_S).round().max(1.0) as u64;
    let start = Instant::now();
    let mut received = 0u64;
    let (contacts, threads) = if let Some(features) = opts.kernel {
        (run_kernel(n, steps, features), 1)
    } else {
        let reception =
            if opts.board { RabReception::Board(Default::default()) } else { RabReception::Ideal };
        let mut spec = world_with(n, opts.rab, 1, reception);
        spec.rab.reflections = opts.reflections;
        spec.rab.own_returns = opts.own_returns;
        spec.rab.body_reflectivity = opts.body_reflectivity;
        let mut sim = Simulation::new(&spec, controllers(n))?;
        sim.set_threads(threads);
        if opts.rab {
            for _ in 0..steps {
                sim.step();
                received += (0..n).map(|i| sim.detections(i).len() as u64).sum::<u64>();
            }
        } else {
            // nothing is read between steps: one hand-over to the threads for all
            sim.step_n(steps);
        }
        (sim.states().iter().map(|s| s.contacts).sum(), threads)
    };
    let wall_s = start.elapsed().as_secs_f64();
    Ok(SwarmReport {
        board: opts.board,
        body_reflectivity: opts.body_reflectivity,
        kernel: opts.kernel.map(|f| f.name()),
        own_returns: opts.own_returns,
        reflections: opts.reflections,
        robots: n,
        steps,
        sim_seconds: steps as f64 * DT_S,
        threads,
        rab: opts.rab,
        wall_s,
        rtf: steps as f64 * DT_S / wall_s,
        robot_steps_per_s: (n as u64 * steps) as f64 / wall_s,
        ns_per_robot_step: wall_s * 1e9 / (n as u64 * steps) as f64,
        peak_rss_bytes: peak_rss_bytes(),
        contacts,
        messages_per_robot_step: received as f64 / (n as u64 * steps) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_matches_the_published_one() {
        // ../shared/bench/layout_10.csv: side 1.25, robot 0 at (0.25, 0.25) heading
        // 4.659389550619531, robot 1 at (0.5, 0.25) heading 1.0047466309895796
        let (side, poses) = layout(10);
        assert_eq!(side, 1.25);
        assert_eq!(poses[0], Pose::new(0.25, 0.25, 4.659389550619531));
        assert_eq!(poses[1], Pose::new(0.5, 0.25, 1.0047466309895796));
        assert_eq!(poses[3], Pose::new(1.0, 0.25, 2.1626140529289333));
        assert_eq!(layout(1000).0, 0.25 * 32.0 + 0.25);
    }

    #[test]
    fn swarm_runs_and_reports() {
        let r = swarm(16, 1.0, 1, true).unwrap();
        assert_eq!((r.robots, r.steps, r.threads, r.rab), (16, 10, 1, true));
        assert!(r.robot_steps_per_s > 0.0 && r.messages_per_robot_step > 0.0);
        let b = swarm_with(16, 1.0, 1, true, true).unwrap();
        assert!(b.board && !r.board && b.messages_per_robot_step > 0.0);
        assert_ne!(b.messages_per_robot_step, r.messages_per_robot_step, "one reading per frame");
        let direct = swarm_opts(
            16,
            1.0,
            1,
            &SwarmOptions { rab: true, reflections: false, own_returns: false, ..SwarmOptions::default() },
        )
        .unwrap();
        assert!(!direct.reflections && direct.messages_per_robot_step < r.messages_per_robot_step);
        let k = swarm_opts(
            16,
            1.0,
            2,
            &SwarmOptions { kernel: Some(KernelFeatures::default()), ..SwarmOptions::default() },
        )
        .unwrap();
        assert_eq!((k.kernel.as_deref(), k.threads, k.steps), (Some("rays"), 1, 10));
    }

    #[test]
    fn the_json_line_round_trips_with_its_keys_in_order() {
        let r = swarm(4, 0.2, 1, false).unwrap();
        let line = serde_json::to_string(&r).unwrap();
        let keys: Vec<&str> = line.split('"').skip(1).step_by(2).collect();
        let mut sorted = keys.clone();
        sorted.sort_unstable();
        assert_eq!(keys, sorted, "the keys of the line stay alphabetical: {line}");
        assert_eq!(keys.len(), 17);
        let back: SwarmReport = serde_json::from_str(&line).unwrap();
        assert_eq!(back, r);
        assert!(
            serde_json::from_str::<SwarmReport>(r#"{"robots": 1}"#).is_err(),
            "a key missing is an error"
        );
    }
}
