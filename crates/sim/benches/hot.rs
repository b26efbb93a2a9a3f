//! The simulator's hot pieces, measured with divan: IR ray casts, the IR noise's
//! normals, one robot's range & bearing reception, and one world step of the swarm
//! workload.
//! Run: `cargo bench -p wallfollow-sim --bench hot`.

use divan::{Bencher, black_box};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use wallfollow_control::{Braitenberg, BraitenbergParams};
use wallfollow_sim::bodies::Bodies;
use wallfollow_sim::ir::{IrModel, IrScratch};
use wallfollow_sim::rab::{RabMedium, RabScratch};
use wallfollow_sim::{
    BodyParams, BoxedController, IrParams, Pose, RabParams, RobotSpec, Simulation, Vec2, WallSpec, Walls,
    WorldSpec,
};

fn main() {
    divan::main();
}

/// A k x k grid of robots 0.25 m apart in a square room (the benchmark.md layout,
/// with simple headings).
fn grid_world(k: usize, rab: bool) -> WorldSpec {
    let side = 0.25 * k as f64 + 0.25;
    let c = [Vec2::new(0.0, 0.0), Vec2::new(side, 0.0), Vec2::new(side, side), Vec2::new(0.0, side)];
    WorldSpec {
        walls: vec![WallSpec { points: c.to_vec(), closed: true }],
        robots: (0..k * k)
            .map(|i| RobotSpec {
                name: format!("r{i}"),
                pose: Pose::new(((i % k) + 1) as f64 * 0.25, ((i / k) + 1) as f64 * 0.25, i as f64 * 2.4),
                body: BodyParams::default(),
                motor_gain: [1.0, 1.0],
                latency_s: 0.0,
            })
            .collect(),
        dt_s: 0.1,
        seed: 1,
        ir: IrParams::default(),
        rab: RabParams { enabled: rab, ..RabParams::default() },
    }
}

fn sim(k: usize, rab: bool) -> Simulation {
    let spec = grid_world(k, rab);
    let n = spec.robots.len();
    let c: Vec<BoxedController> =
        (0..n).map(|_| Box::new(Braitenberg::new(BraitenbergParams::default())) as BoxedController).collect();
    Simulation::new(&spec, c).expect("valid world")
}

fn scene(k: usize) -> (WorldSpec, Walls, Bodies) {
    let spec = grid_world(k, true);
    let walls = Walls::new(&spec.walls);
    let mut bodies = Bodies::new();
    let radii: Vec<f64> = spec.robots.iter().map(|r| r.body.radius_m).collect();
    bodies.rebuild(spec.robots.iter().map(|r| r.pose.position()), &radii);
    // as the simulator does each step when bodies reflect range & bearing signals
    bodies.index_close(wallfollow_sim::rab::CLOSE_M);
    (spec, walls, bodies)
}

/// All 8 IR sensors of one robot next to a wall and a neighbour.
#[divan::bench]
fn ir_eight_rays(b: Bencher) {
    let (spec, walls, bodies) = scene(10);
    let ir = IrModel::new(IrParams::default());
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut scratch = IrScratch::with_capacity(32);
    let pose = spec.robots[0].pose;
    b.bench_local(|| ir.sense(black_box(&pose), 0, &walls, &bodies, &mut rng, &mut scratch));
}

/// The IR noise of one robot-step: eight standard normals, one table look-up.
#[divan::bench]
fn eight_normals(b: Bencher) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    b.bench_local(|| wallfollow_sim::normal::standard_normals::<8, _>(&mut rng));
}

/// One robot's range & bearing reception (direct paths and reflections) in the
/// middle of a 32 x 32 swarm, with warm buffers as the simulation's (no allocation).
#[divan::bench]
fn rab_one_receiver(b: Bencher) {
    let (spec, walls, bodies) = scene(32);
    let rab = RabMedium::new(RabParams::default());
    let poses: Vec<Pose> = spec.robots.iter().map(|r| r.pose).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut out = Vec::with_capacity(256);
    let mut scratch = RabScratch::with_capacity(128);
    let me = 16 * 32 + 16;
    b.bench_local(|| {
        rab.receive_with(black_box(me), &poses, &walls, &bodies, &mut rng, &mut out, &mut scratch)
    });
}

/// One step of the swarm workload (IR only), for N robots.
#[divan::bench(args = [100, 1024, 10_000])]
fn world_step_ir(b: Bencher, n: usize) {
    let k = (n as f64).sqrt().ceil() as usize;
    let mut s = sim(k, false);
    b.bench_local(|| s.step());
}

/// One step of the swarm workload with every robot emitting (reflections on).
#[divan::bench(args = [100, 1024])]
fn world_step_rab(b: Bencher, n: usize) {
    let k = (n as f64).sqrt().ceil() as usize;
    let mut s = sim(k, true);
    b.bench_local(|| s.step());
}
