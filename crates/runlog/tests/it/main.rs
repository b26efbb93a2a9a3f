//! Reading run directories written by hand: a simulated run, a run on robots (no
//! ground truth), and malformed ones.

use std::fs;
use std::path::PathBuf;
use wallfollow_runlog::{Provenance, RunLog, RunLogError, Source};

struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Dir {
        let p = std::env::temp_dir().join(format!("wallfollow-runlog-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&p);
        fs::create_dir_all(&p).unwrap();
        Dir(p)
    }
    fn write(&self, name: &str, text: &str) -> &Dir {
        fs::write(self.0.join(name), text).unwrap();
        self
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn world(source: &str) -> String {
    format!(
        r#"{{"format": 1, "wallfollow_version": "0.1.0", "scenario": "s", "source": "{source}", "seed": 3,
        "dt_s": 0.032, "duration_s": 0.064,
        "walls": [{{"points": [[0,0],[1,0],[1,1]], "closed": true, "segments": [[0,0,1,0],[1,0,1,1],[1,1,0,0]]}}],
        "robots": [
          {{"name": "leader", "color": [214,39,40], "radius_m": 0.035, "start": [0.1,0.1,0], "controller": "wall_follow"}},
          {{"name": "f,1", "color": [44,160,44], "radius_m": 0.035, "start": [0.2,0.1,0], "controller": "track",
            "target": "leader", "ir_threshold": 150}}],
        "ir": {{"positions_m": [[0,0],[0,0],[0,0],[0,0],[0,0],[0,0],[0,0],[0,0]],
                "angles_rad": [0,1,2,3,4,5,6,7], "max_raw": 4095}},
        "rab_range_m": 0.8}}"#
    )
}

const TRAJ: &str = "t,robot,x,y,theta,mode,left_rad_s,right_rad_s,clearance_m,contacts,ir_max,steered_sender,steered_provenance
0.032,leader,0.1,0.1,0.0,wall_follow,1.0,1.0,0.05,0,80,,
0.032,\"f,1\",0.2,0.1,0.0,tracking,1.0,1.0,0.05,0,90,leader,wall
0.064,leader,0.11,0.1,0.01,wall_follow,1.0,1.0,0.05,0,81,,
0.064,\"f,1\",0.21,0.1,0.0,avoiding,1.0,1.0,0.05,1,200,,
";

const DET: &str =
    "t,robot,index,sender,bearing_rad,range_m,provenance,surface,true_bearing_rad,path_m,steered
0.032,\"f,1\",0,leader,3.1,0.1,direct,,3.14,0.1,0
0.032,\"f,1\",1,leader,-0.5,0.3,wall,wall0.segment1,-0.5,0.3,1
0.064,\"f,1\",0,leader,3.1,0.1,body,\"f,1\",3.14,0.1,0
";

const IR: &str = "t,robot,ir0,ir1,ir2,ir3,ir4,ir5,ir6,ir7
0.032,leader,80,1,2,3,4,5,6,7
0.032,\"f,1\",90,1,2,3,4,5,6,7
";

fn sim_dir(tag: &str) -> Dir {
    let d = Dir::new(tag);
    d.write("world.json", &world("simulation"))
        .write("summary.json", "{\"scenario\": \"s\"}\n")
        .write("trajectory.csv", TRAJ)
        .write("detections.csv", DET)
        .write("ir.csv", IR);
    d
}

#[test]
fn a_simulated_run_reads_whole() {
    let d = sim_dir("sim");
    let run = RunLog::read(&d.0).unwrap();
    assert!(run.ground_truth());
    assert_eq!(run.world.robots[1].target.as_deref(), Some("leader"));
    assert_eq!(run.pose_count(), 4);
    assert_eq!(run.time_range(), [0.032, 0.064]);
    let f = &run.tracks[1];
    assert_eq!(f.x, [0.2, 0.21]);
    assert_eq!(run.modes[f.mode[1] as usize], "avoiding");
    assert_eq!(f.steered_sender, [Some(0), None]);
    assert_eq!(f.steered_provenance, [Some(Provenance::Wall), None]);
    assert_eq!(f.contacts, [Some(0), Some(1)]);
    let dets = &run.detections[1];
    assert_eq!(dets.len(), 3);
    assert!(run.detections[0].is_empty());
    assert!(dets[1].steered && !dets[0].steered);
    assert_eq!(run.surface(&dets[1]), Some("wall0.segment1"));
    assert_eq!(run.surface(&dets[2]), Some("f,1"));
    assert_eq!(run.surface(&dets[0]), None);
    assert_eq!(run.ir[1].values, [[90, 1, 2, 3, 4, 5, 6, 7]]);
    assert_eq!(run.ir[0].t, [0.032]);
}

#[test]
fn a_run_on_robots_reads_without_ground_truth() {
    let d = Dir::new("robot");
    d.write("world.json", &world("robot")).write("summary.json", "{\"lockstep\": true}\n").write(
        "trajectory.csv",
        "t,robot,x,y,theta,mode,left_rad_s,right_rad_s,clearance_m,contacts,ir_max,steered_sender,steered_provenance
0.032,leader,0.1,0.1,0.0,no_sensors,0.0,0.0,,,0,,
0.032,\"f,1\",0.2,0.1,0.0,tracking,1.0,1.0,,,90,7,
",
    );
    d.write(
        "detections.csv",
        "t,robot,index,sender,bearing_rad,range_m,provenance,surface,true_bearing_rad,path_m,steered
0.032,\"f,1\",0,7,3.1,0.1,,,,,1
",
    );
    let run = RunLog::read(&d.0).unwrap();
    assert_eq!(run.world.source, Source::Robot);
    assert!(!run.ground_truth());
    assert!(!run.has_ir && run.has_detections);
    assert_eq!(run.tracks[0].clearance_m, [None]);
    assert_eq!(run.tracks[0].contacts, [None]);
    // sender 7 is no robot of the run: kept as unknown
    assert_eq!(run.tracks[1].steered_sender, [None]);
    let det = &run.detections[1][0];
    assert_eq!((det.sender, det.provenance, det.true_bearing_rad, det.path_m), (None, None, None, None));
    assert!(det.steered);
}

fn err(d: &Dir) -> String {
    let e: RunLogError = RunLog::read(&d.0).expect_err("must fail");
    let s = e.to_string();
    assert!(!s.contains('\n'), "one line: {s}");
    s
}

#[test]
fn bad_directories_name_the_file_and_line() {
    let missing = Dir::new("missing");
    let gone = missing.0.join("nope");
    assert!(RunLog::read(&gone).unwrap_err().to_string().ends_with("nope: no such directory"));

    let empty = Dir::new("empty");
    assert!(err(&empty).contains("not a run directory"));

    let no_world = Dir::new("noworld");
    no_world.write("summary.json", "{}").write("trajectory.csv", TRAJ);
    assert!(err(&no_world).contains("world.json: missing"), "{}", err(&no_world));

    let cases: [(&str, &str, &str); 7] = [
        ("trajectory.csv", "t,robot,x,y\n", "trajectory.csv:1: no column \"theta\""),
        (
            "trajectory.csv",
            &TRAJ.replace("0.11,", "zz,"),
            "trajectory.csv:4: column x: \"zz\" is not a finite number",
        ),
        ("trajectory.csv", &TRAJ.replace("0.064,leader", "0.064,ghost"), "trajectory.csv:4: robot \"ghost\""),
        (
            "trajectory.csv",
            &TRAJ.replace("0.064,leader", "0.010,leader"),
            "trajectory.csv:4: t 0.01 is before",
        ),
        (
            "detections.csv",
            &DET.replace(",1\n0.064", "\n0.064"),
            "detections.csv:3: 10 fields where the header has 11",
        ),
        ("ir.csv", &IR.replace("90,", "-9,"), "ir.csv:3: column ir0: \"-9\" is not a raw IR value"),
        ("world.json", "{\"format\": 1}", "world.json: missing field"),
    ];
    for (file, text, want) in cases {
        let d = sim_dir("bad");
        d.write(file, text);
        let e = err(&d);
        assert!(e.contains(want), "{file}: {e} lacks {want}");
        assert!(e.contains(&d.0.join(file).display().to_string()), "{e} names the path");
    }
}
