//! One e-puck following the walls of an L-notched room (paper Fig. 4), printing how
//! far its rim stays from the walls, and failing if it touches one or strays from its
//! set point. Run: `cargo run -p wallfollow-sim --example leader`.
use wallfollow_control::{WallFollow, WallFollowParams};
use wallfollow_sim::{
    BodyParams, IrParams, Pose, RabParams, RobotSpec, Simulation, Vec2, WallSpec, WorldSpec,
};

fn main() {
    let pts =
        [[0.0, 0.0], [1.2, 0.0], [1.2, 0.9], [0.8, 0.9], [0.8, 0.55], [0.4, 0.55], [0.4, 0.9], [0.0, 0.9]];
    let spec = WorldSpec {
        walls: vec![WallSpec { points: pts.iter().map(|p| Vec2::new(p[0], p[1])).collect(), closed: true }],
        robots: vec![RobotSpec {
            name: "leader".into(),
            pose: Pose::new(0.30, 0.085, 0.0),
            body: BodyParams::default(),
            motor_gain: [1.0, 1.0],
            latency_s: 0.0,
        }],
        dt_s: 0.032,
        seed: 7,
        ir: IrParams::default(),
        rab: RabParams::default(),
    };
    let mut sim =
        Simulation::new(&spec, vec![Box::new(WallFollow::new(WallFollowParams::default()))]).unwrap();
    let (mut sum2, mut n, mut max_e, mut min_c) = (0.0, 0usize, 0.0f64, 1.0f64);
    let steps = (120.0 / spec.dt_s) as usize;
    for k in 0..steps {
        sim.step();
        let st = sim.states()[0];
        let e = st.clearance_m - 0.05;
        min_c = min_c.min(st.clearance_m);
        if k > 100 {
            sum2 += e * e;
            n += 1;
            max_e = max_e.max(e.abs());
        }
        if k % 200 == 0 {
            println!(
                "t={:.1} pose=({:.3},{:.3},{:.2}) clr={:.4} mode={:?}",
                sim.time_s(),
                st.pose.x,
                st.pose.y,
                st.pose.theta,
                st.clearance_m,
                st.decision.mode
            );
        }
    }
    let st = sim.states()[0];
    println!(
        "rms={:.4} max={:.4} min_clearance={:.4} contacts={}",
        (sum2 / n as f64).sqrt(),
        max_e,
        min_c,
        st.contacts
    );
    // The example doubles as a smoke test (`.ci/run` runs it): the paper's Fig. 4
    // leader keeps to its 5 cm set point without touching a wall.
    let rms = (sum2 / n as f64).sqrt();
    assert!(st.contacts == 0, "the leader touched a wall {} times", st.contacts);
    assert!(min_c > 0.02, "the leader came within {min_c:.4} m of a wall");
    assert!(rms < 0.01, "wall distance error {rms:.4} m RMS, expected under 1 cm");
}
