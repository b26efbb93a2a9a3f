//! Round trip: a run directory exported, read back with the `mcap` crate's reader,
//! every channel compared with the run.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use wallfollow_runlog::{IrRing, Robot, RunLog, Source, Wall, World};

/// A temporary directory removed on drop.
struct Dir(PathBuf);

impl Dir {
    fn new(tag: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("wallfollow-mcap-it-{}-{tag}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

fn robot(name: &str, color: [u8; 3], controller: &str, target: Option<&str>) -> Robot {
    Robot {
        name: name.into(),
        color,
        radius_m: 0.037,
        start: [0.1, 0.1, 0.0],
        controller: controller.into(),
        target: target.map(Into::into),
        ir_threshold: target.map(|_| 150),
    }
}

/// A small run: two robots, three steps, detections with every provenance and a
/// step that has detections but no trajectory row, and IR readings.
fn write_run(dir: &Path) {
    let world = World {
        format: wallfollow_runlog::WORLD_FORMAT,
        wallfollow_version: "0.1.0".into(),
        scenario: "tiny".into(),
        description: Some("two robots".into()),
        source: Source::Simulation,
        seed: 7,
        dt_s: 0.032,
        duration_s: 0.1,
        walls: vec![
            Wall::new(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]], true),
            Wall::new(vec![[0.4, 0.4], [0.6, 0.4]], false),
        ],
        robots: vec![
            robot("leader", [255, 0, 0], "wall_follow", None),
            robot("follower", [0, 128, 0], "track", Some("leader")),
        ],
        ir: IrRing { positions_m: [[0.0; 2]; 8], angles_rad: [0.0; 8], max_raw: 4095 },
        rab_range_m: 0.8,
    };
    fs::write(dir.join("world.json"), serde_json::to_string(&world).unwrap()).unwrap();
    fs::write(dir.join("summary.json"), r#"{"scenario":"tiny","seed":7,"steps":3}"#).unwrap();
    fs::write(
        dir.join("trajectory.csv"),
        "t,robot,x,y,theta,mode,left_rad_s,right_rad_s,clearance_m,contacts,ir_max,steered_sender,steered_provenance\n\
         0.032,leader,0.300000,0.100000,0.000000,wall_follow,3.0,4.0,0.04,0,147,leader,wall\n\
         0.032,follower,0.150000,0.100000,0.100000,tracking,4.0,5.0,0.04,0,146,leader,direct\n\
         0.064,leader,0.310000,0.101000,0.010000,wall_lost,3.0,4.0,0.04,0,138,,\n\
         0.064,follower,0.160000,0.101000,0.110000,avoiding,4.0,5.0,0.04,0,160,,\n\
         0.096,leader,0.320000,0.102000,0.020000,wall_follow,3.0,4.0,0.04,1,120,,\n\
         0.096,follower,0.170000,0.102000,3.100000,tracking,4.0,5.0,0.04,0,100,leader,body\n",
    )
    .unwrap();
    fs::write(
        dir.join("detections.csv"),
        "t,robot,index,sender,bearing_rad,range_m,provenance,surface,true_bearing_rad,path_m,steered\n\
         0.032,leader,0,follower,-3.1,0.19,direct,,3.14,0.15,0\n\
         0.032,leader,1,leader,-1.6,0.07,wall,wall0.segment0,-1.57,0.15,1\n\
         0.032,follower,0,leader,0.0,0.15,direct,,0.0,0.15,1\n\
         0.032,follower,1,leader,0.5,0.30,corner,wall0.segment1,0.4,0.3,0\n\
         0.080,follower,0,leader,0.1,0.16,wall,wall0.segment0,0.1,0.2,0\n\
         0.096,follower,0,leader,0.0,0.15,body,leader,0.0,0.15,1\n",
    )
    .unwrap();
    let mut ir = String::from("t,robot,ir0,ir1,ir2,ir3,ir4,ir5,ir6,ir7\n");
    for t in ["0.032", "0.064", "0.096"] {
        for (k, r) in ["leader", "follower"].iter().enumerate() {
            ir.push_str(&format!("{t},{r},{k},1,2,3,4,5,6,4095\n"));
        }
    }
    fs::write(dir.join("ir.csv"), ir).unwrap();
}

struct Read {
    /// topic -> (log time, publish time, JSON) in file order
    messages: BTreeMap<String, Vec<(u64, u64, serde_json::Value)>>,
    schemas: BTreeMap<String, (String, String, String)>,
    summary: mcap::Summary,
    bytes: Vec<u8>,
}

fn read_back(path: &Path) -> Read {
    let bytes = fs::read(path).unwrap();
    let mut messages: BTreeMap<String, Vec<_>> = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let s = m.channel.schema.as_ref().expect("every channel has a schema");
        schemas.insert(
            m.channel.topic.clone(),
            (s.name.clone(), s.encoding.clone(), m.channel.message_encoding.clone()),
        );
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        messages.entry(m.channel.topic.clone()).or_default().push((m.log_time, m.publish_time, v));
    }
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
    Read { messages, schemas, summary, bytes }
}

fn times(r: &Read, topic: &str) -> Vec<u64> {
    r.messages.get(topic).map(|v| v.iter().map(|m| m.0).collect()).unwrap_or_default()
}

#[test]
fn an_export_reads_back_channel_by_channel() {
    let d = Dir::new("roundtrip");
    write_run(&d.0);
    let log = RunLog::read(&d.0).unwrap();
    let out = d.0.join("run.mcap");
    let stats = wallfollow_mcap::export(&log, &out).unwrap();
    let r = read_back(&out);
    assert_eq!(stats.bytes, r.bytes.len() as u64);

    // channels and schemas
    let mut want = BTreeMap::new();
    want.insert("/tf".to_string(), "foxglove.FrameTransform");
    want.insert("/scene/walls".into(), "foxglove.SceneUpdate");
    want.insert("/scene/robots".into(), "foxglove.SceneUpdate");
    for n in ["leader", "follower"] {
        want.insert(format!("/robots/{n}/pose"), "foxglove.PoseInFrame");
        want.insert(format!("/robots/{n}/state"), "wallfollow.RobotState");
        want.insert(format!("/robots/{n}/detections"), "wallfollow.Detections");
        want.insert(format!("/robots/{n}/rays"), "foxglove.SceneUpdate");
        want.insert(format!("/robots/{n}/ir"), "wallfollow.IrReadings");
    }
    let got: BTreeMap<String, &str> = r.schemas.iter().map(|(t, s)| (t.clone(), s.0.as_str())).collect();
    assert_eq!(got, want);
    assert!(r.schemas.values().all(|s| s.1 == "jsonschema" && s.2 == "json"));
    for s in r.summary.schemas.values() {
        let text: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(text["title"], s.name.as_str());
    }

    // counts: the statistics, the stats returned, and the messages agree
    let stats_counts = &r.summary.stats.as_ref().unwrap().channel_message_counts;
    for (id, ch) in &r.summary.channels {
        let n = r.messages.get(&ch.topic).map_or(0, Vec::len) as u64;
        assert_eq!(stats_counts.get(id).copied().unwrap_or(0), n, "{}", ch.topic);
        assert!(stats.topics.contains(&(ch.topic.clone(), n)), "{}", ch.topic);
    }
    assert_eq!(stats.messages, r.summary.stats.as_ref().unwrap().message_count);

    // times: sim time in ns, publish = log, the `timestamp` field agrees
    let steps = vec![32_000_000, 64_000_000, 96_000_000];
    for n in ["leader", "follower"] {
        assert_eq!(times(&r, &format!("/robots/{n}/pose")), steps, "{n}");
        assert_eq!(times(&r, &format!("/robots/{n}/state")), steps, "{n}");
        assert_eq!(times(&r, &format!("/robots/{n}/ir")), steps, "{n}");
    }
    assert_eq!(times(&r, "/tf").len(), 6);
    assert_eq!(times(&r, "/scene/walls"), [32_000_000]);
    assert_eq!(times(&r, "/scene/robots"), [32_000_000]);
    // the follower's detection at 0.080 s has no trajectory row: a message of its own
    assert_eq!(times(&r, "/robots/follower/detections"), [32_000_000, 64_000_000, 80_000_000, 96_000_000]);
    assert_eq!(times(&r, "/robots/follower/rays"), [32_000_000, 64_000_000, 80_000_000, 96_000_000]);
    assert_eq!(times(&r, "/robots/leader/detections"), steps);
    for (topic, ms) in &r.messages {
        for (lt, pt, v) in ms {
            assert_eq!(lt, pt, "{topic}");
            if let Some(ts) = v.get("timestamp") {
                assert_eq!(
                    ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap(),
                    *lt,
                    "{topic}"
                );
            }
        }
    }
    let all: Vec<u64> = mcap::MessageStream::new(&r.bytes).unwrap().map(|m| m.unwrap().log_time).collect();
    assert!(all.windows(2).all(|w| w[0] <= w[1]), "written in time order");

    // contents
    let poses = &r.messages["/robots/follower/pose"];
    assert_eq!(poses[2].2["pose"]["position"]["x"], 0.17);
    assert_eq!(poses[2].2["frame_id"], "world");
    let q = &poses[2].2["pose"]["orientation"];
    let yaw = 2.0 * q["z"].as_f64().unwrap().atan2(q["w"].as_f64().unwrap());
    assert!((yaw - 3.1).abs() < 1e-12);
    let modes: Vec<&str> =
        r.messages["/robots/follower/state"].iter().map(|m| m.2["mode"].as_str().unwrap()).collect();
    assert_eq!(modes, ["tracking", "avoiding", "tracking"]);
    let st = &r.messages["/robots/leader/state"][1].2;
    assert!(st["steered_sender"].is_null() && st["steered_provenance"].is_null());
    assert_eq!(r.messages["/robots/follower/state"][2].2["steered_provenance"], "body");
    let d0 = &r.messages["/robots/leader/detections"][0].2["detections"];
    assert_eq!(d0.as_array().unwrap().len(), 2);
    assert_eq!(d0[1]["provenance"], "wall");
    assert_eq!(d0[1]["surface"], "wall0.segment0");
    assert_eq!(d0[1]["steered"], true);
    assert_eq!(d0[0]["sender"], "follower");
    let empty = &r.messages["/robots/leader/detections"][1].2["detections"];
    assert_eq!(empty.as_array().unwrap().len(), 0, "a step without detections clears them");
    // rays: one line per detection from the receiver along the measured bearing
    let rays = &r.messages["/robots/follower/rays"];
    let lines = rays[0].2["entities"][0]["lines"].as_array().unwrap();
    assert_eq!(lines.len(), 2);
    let p = &lines[1]["points"];
    assert_eq!(p[0]["x"], 0.15);
    let (ex, ey) = (0.15 + 0.30 * (0.1f64 + 0.5).cos(), 0.1 + 0.30 * (0.1f64 + 0.5).sin());
    assert!(
        (p[1]["x"].as_f64().unwrap() - ex).abs() < 1e-12 && (p[1]["y"].as_f64().unwrap() - ey).abs() < 1e-12
    );
    assert!(
        lines[0]["thickness"].as_f64().unwrap() > lines[1]["thickness"].as_f64().unwrap(),
        "steered is wider"
    );
    assert_ne!(lines[0]["color"], lines[1]["color"], "direct and corner differ");
    assert_eq!(rays[1].2["entities"][0]["lines"].as_array().unwrap().len(), 0);
    assert_eq!(
        r.messages["/robots/follower/ir"][1].2["values"],
        serde_json::json!([1, 1, 2, 3, 4, 5, 6, 4095])
    );
    assert_eq!(r.messages["/robots/follower/ir"][1].2["threshold"], 150);
    // the scene: five boxes for the walls' five segments, a disc per robot in its frame
    let walls = &r.messages["/scene/walls"][0].2["entities"][0];
    assert_eq!(walls["cubes"].as_array().unwrap().len(), 5);
    assert_eq!(walls["lines"].as_array().unwrap().len(), 2);
    let ents = r.messages["/scene/robots"][0].2["entities"].as_array().unwrap().clone();
    assert_eq!(
        ents.iter().map(|e| e["frame_id"].as_str().unwrap()).collect::<Vec<_>>(),
        ["leader", "follower"]
    );
    assert!(ents.iter().all(|e| e["frame_locked"] == true));
    assert_eq!(ents[0]["cylinders"][0]["color"]["r"], 1.0);
    // metadata
    let idx = r.summary.metadata_indexes.iter().find(|m| m.name == "wallfollow").expect("metadata");
    let md = mcap::read::metadata(&r.bytes, idx).unwrap();
    assert_eq!(md.metadata["scenario"], "tiny");
    assert_eq!(md.metadata["seed"], "7");
    assert_eq!(md.metadata["source"], "simulation");
}

#[test]
fn the_same_run_gives_the_same_bytes() {
    let d = Dir::new("determinism");
    write_run(&d.0);
    let log = RunLog::read(&d.0).unwrap();
    wallfollow_mcap::export(&log, &d.0.join("a.mcap")).unwrap();
    let log = RunLog::read(&d.0).unwrap();
    wallfollow_mcap::export(&log, &d.0.join("b.mcap")).unwrap();
    assert_eq!(fs::read(d.0.join("a.mcap")).unwrap(), fs::read(d.0.join("b.mcap")).unwrap());
}

#[test]
fn a_run_without_detections_or_ir_has_no_such_channels() {
    let d = Dir::new("bare");
    write_run(&d.0);
    fs::remove_file(d.0.join("detections.csv")).unwrap();
    fs::remove_file(d.0.join("ir.csv")).unwrap();
    let log = RunLog::read(&d.0).unwrap();
    let out = d.0.join("bare.mcap");
    wallfollow_mcap::export(&log, &out).unwrap();
    let r = read_back(&out);
    assert!(
        r.schemas.keys().all(|t| !t.ends_with("/detections") && !t.ends_with("/rays") && !t.ends_with("/ir"))
    );
    assert_eq!(times(&r, "/tf").len(), 6);
}

#[test]
fn a_failed_export_leaves_the_old_file_and_no_temporary() {
    let d = Dir::new("fail");
    write_run(&d.0);
    let log = RunLog::read(&d.0).unwrap();
    // into a missing directory
    let e = wallfollow_mcap::export(&log, &d.0.join("no/such/x.mcap")).unwrap_err();
    assert!(e.is_input() && e.to_string().contains("no/such/x.mcap"), "{e}");
    // onto a directory: written, then the rename fails; the directory stays
    fs::create_dir(d.0.join("taken.mcap")).unwrap();
    fs::write(d.0.join("taken.mcap/keep"), b"keep").unwrap();
    let e = wallfollow_mcap::export(&log, &d.0.join("taken.mcap")).unwrap_err();
    assert!(e.to_string().contains("taken.mcap"), "{e}");
    assert_eq!(fs::read(d.0.join("taken.mcap/keep")).unwrap(), b"keep");
    let names: Vec<String> =
        fs::read_dir(&d.0).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    assert!(names.iter().all(|n| !wallfollow_fsio::is_temporary(n)), "{names:?}");
}

#[test]
fn a_time_before_the_start_is_refused_naming_the_log() {
    let d = Dir::new("negative");
    write_run(&d.0);
    let traj = d.0.join("trajectory.csv");
    let text = fs::read_to_string(&traj).unwrap().replacen("\n0.032,leader,", "\n-0.032,leader,", 1);
    fs::write(&traj, text).unwrap();
    let log = RunLog::read(&d.0).unwrap();
    let out = d.0.join("neg.mcap");
    let e = wallfollow_mcap::export(&log, &out).unwrap_err();
    assert!(e.is_input());
    let msg = e.to_string();
    assert!(msg.contains("trajectory.csv") && msg.contains("leader") && msg.contains("-0.032"), "{msg}");
    assert!(!out.exists());
}
