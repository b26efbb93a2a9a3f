#!/usr/bin/env python3
"""Checks a `wallfollow export RUN_DIR --mcap FILE` file against the run's own CSV
files, reading the MCAP file with the PyPI `mcap` package (an independent reader:
not the Rust crate that wrote it) and the CSV files with Python's csv module.

    check_mcap.py RUN_DIR FILE.mcap

Checks: the header; the channels (topics, message and schema encodings, schema
names, every schema a JSON Schema titled by its name); per channel the message
count, against trajectory.csv, detections.csv and ir.csv; every log time equal to
round(t * 1e9) of its rows and to the message's own `timestamp`; poses, modes,
detections and IR values equal to the rows; the scene (walls, robots); the
statistics and the metadata record. Prints one line per failed check, then
`mcap: N passed, M failed`; exits 1 if any failed.
"""

import csv
import json
import math
import os
import sys
from collections import defaultdict

from mcap.reader import make_reader

SCHEMAS = {
    "pose": "foxglove.PoseInFrame",
    "state": "wallfollow.RobotState",
    "detections": "wallfollow.Detections",
    "rays": "foxglove.SceneUpdate",
    "ir": "wallfollow.IrReadings",
}


class Checks:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, ok, what):
        if ok:
            self.passed += 1
        else:
            self.failed += 1
            print(f"FAIL: {what}")
        return ok


def ns(t):
    """A log's time (text, s) as the exporter's nanoseconds."""
    return round(float(t) * 1e9)


def stamp(m):
    return m["timestamp"]["sec"] * 1_000_000_000 + m["timestamp"]["nsec"]


def read_csv(path):
    if not os.path.exists(path):
        return None
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def opt_float(s):
    return None if s == "" else float(s)


def yaw(q):
    return math.atan2(2.0 * (q["w"] * q["z"] + q["x"] * q["y"]), 1.0 - 2.0 * (q["y"] ** 2 + q["z"] ** 2))


def angle_close(a, b):
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return abs(d) < 1e-9


def main():
    if len(sys.argv) != 3:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    run_dir, path = sys.argv[1], sys.argv[2]
    c = Checks()

    traj = read_csv(os.path.join(run_dir, "trajectory.csv"))
    dets = read_csv(os.path.join(run_dir, "detections.csv"))
    irs = read_csv(os.path.join(run_dir, "ir.csv"))
    with open(os.path.join(run_dir, "summary.json")) as f:
        summary = json.load(f)
    world_path = os.path.join(run_dir, "world.json")
    world = None
    if os.path.exists(world_path):
        with open(world_path) as f:
            world = json.load(f)
    if world is not None:
        robots = [r["name"] for r in world["robots"]]
    else:
        robots = list(dict.fromkeys(r["robot"] for r in traj))
    traj_by = defaultdict(list)
    for r in traj:
        traj_by[r["robot"]].append(r)
    det_by = defaultdict(list)
    for r in dets or []:
        det_by[r["robot"]].append(r)
    ir_by = defaultdict(list)
    for r in irs or []:
        ir_by[r["robot"]].append(r)

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        header = reader.get_header()
        c.check(header.library.startswith("wallfollow "), f"header library {header.library!r}")
        c.check(header.profile == "", f"header profile {header.profile!r}")
        s = reader.get_summary()
        c.check(s is not None and s.statistics is not None, "summary with statistics")
        topics = {ch.topic: ch for ch in s.channels.values()}

        # the channels: exactly the expected topics, each with its schema
        expected = {"/tf": "foxglove.FrameTransform", "/scene/walls": "foxglove.SceneUpdate",
                    "/scene/robots": "foxglove.SceneUpdate"}
        for name in robots:
            for kind in ["pose", "state"] + (["detections", "rays"] if dets is not None else []) + (
                    ["ir"] if irs is not None else []):
                expected[f"/robots/{name}/{kind}"] = SCHEMAS[kind]
        c.check(set(topics) == set(expected),
                f"topics: extra {sorted(set(topics) - set(expected))}, missing {sorted(set(expected) - set(topics))}")
        for topic, want in expected.items():
            ch = topics.get(topic)
            if ch is None:
                continue
            sc = s.schemas.get(ch.schema_id)
            c.check(ch.message_encoding == "json", f"{topic}: message encoding {ch.message_encoding!r}")
            c.check(sc is not None and sc.name == want, f"{topic}: schema {sc and sc.name!r}, want {want}")
            if sc is not None:
                c.check(sc.encoding == "jsonschema", f"{topic}: schema encoding {sc.encoding!r}")
                try:
                    js = json.loads(sc.data)
                    c.check(js.get("title") == want and js.get("type") == "object", f"{topic}: schema text")
                except ValueError as e:
                    c.check(False, f"{topic}: schema is not JSON: {e}")

        # every message, in file order
        msgs = defaultdict(list)
        last = -1
        ordered = True
        for _, ch, m in reader.iter_messages(log_time_order=False):
            d = json.loads(m.data)
            msgs[ch.topic].append((m.log_time, m.publish_time, d))
            if m.log_time < last:
                ordered = False
            last = max(last, m.log_time)
        c.check(ordered, "messages are written in log-time order")
        for topic, ms in msgs.items():
            c.check(all(lt == pt for lt, pt, _ in ms), f"{topic}: publish time = log time")
            with_stamp = [(lt, d) for lt, _, d in ms if "timestamp" in d]
            c.check(all(lt == stamp(d) for lt, d in with_stamp), f"{topic}: timestamp field = log time")

        st = s.statistics
        counted = {t: len(ms) for t, ms in msgs.items()}
        for cid, ch in s.channels.items():
            c.check(st.channel_message_counts.get(cid, 0) == counted.get(ch.topic, 0),
                    f"{ch.topic}: statistics count {st.channel_message_counts.get(cid, 0)} vs {counted.get(ch.topic, 0)}")
        all_t = [ns(r["t"]) for r in traj]
        if all_t:
            c.check(st.message_start_time == min(all_t), f"start time {st.message_start_time} vs {min(all_t)}")
            c.check(st.message_end_time == max(all_t + [ns(r["t"]) for r in (dets or []) + (irs or [])]),
                    f"end time {st.message_end_time}")

        # /tf: one transform per trajectory row
        tf = msgs.get("/tf", [])
        c.check(len(tf) == len(traj), f"/tf: {len(tf)} messages, trajectory.csv has {len(traj)} rows")
        tf_by = defaultdict(list)
        for lt, _, d in tf:
            tf_by[d["child_frame_id"]].append((lt, d))
            if d["parent_frame_id"] != "world":
                c.check(False, f"/tf: parent {d['parent_frame_id']!r}")
                break

        for name in robots:
            rows = traj_by[name]
            want_t = [ns(r["t"]) for r in rows]
            base = f"/robots/{name}"
            # poses
            poses = msgs.get(f"{base}/pose", [])
            c.check(len(poses) == len(rows), f"{base}/pose: {len(poses)} messages, {len(rows)} rows")
            c.check([lt for lt, _, _ in poses] == want_t, f"{base}/pose: log times = trajectory.csv t")
            c.check(all(d["pose"]["position"]["x"] == float(r["x"]) and d["pose"]["position"]["y"] == float(r["y"])
                        and angle_close(yaw(d["pose"]["orientation"]), float(r["theta"]))
                        for (_, _, d), r in zip(poses, rows)), f"{base}/pose: x, y, theta = trajectory.csv")
            c.check([lt for lt, _ in tf_by[name]] == want_t, f"/tf {name}: log times = trajectory.csv t")
            c.check(all(d["translation"]["x"] == float(r["x"]) and d["translation"]["y"] == float(r["y"])
                        for (_, d), r in zip(tf_by[name], rows)), f"/tf {name}: translation = trajectory.csv")
            # modes
            states = msgs.get(f"{base}/state", [])
            c.check(len(states) == len(rows), f"{base}/state: {len(states)} messages, {len(rows)} rows")
            c.check([lt for lt, _, _ in states] == want_t, f"{base}/state: log times = trajectory.csv t")
            c.check([d["mode"] for _, _, d in states] == [r["mode"] for r in rows], f"{base}/state: modes")
            c.check([d["steered_sender"] or "" for _, _, d in states] == [r["steered_sender"] for r in rows],
                    f"{base}/state: steered senders")
            # detections: one message per step with a row, listing that step's rows
            if dets is not None:
                drows = det_by[name]
                steps = sorted(set(want_t) | {ns(r["t"]) for r in drows})
                dm = msgs.get(f"{base}/detections", [])
                c.check([lt for lt, _, _ in dm] == steps, f"{base}/detections: one message per step ({len(dm)} vs {len(steps)})")
                listed = [x for _, _, d in dm for x in d["detections"]]
                c.check(len(listed) == len(drows), f"{base}/detections: {len(listed)} detections, {len(drows)} rows")
                per_t = defaultdict(int)
                for r in drows:
                    per_t[ns(r["t"])] += 1
                c.check(all(len(d["detections"]) == per_t.get(lt, 0) for lt, _, d in dm),
                        f"{base}/detections: each step's count")
                same = all(
                    (x["sender"] or "") == r["sender"] and x["bearing_rad"] == float(r["bearing_rad"])
                    and x["range_m"] == float(r["range_m"]) and (x["provenance"] or "") == r["provenance"]
                    and (x["surface"] or "") == r["surface"] and x["steered"] == (r["steered"] == "1")
                    and x["index"] == int(r["index"]) and x["path_m"] == opt_float(r["path_m"])
                    for x, r in zip(listed, drows))
                c.check(same, f"{base}/detections: fields = detections.csv")
                rays = msgs.get(f"{base}/rays", [])
                c.check([lt for lt, _, _ in rays] == steps, f"{base}/rays: one update per step")
                c.check(all(len(d["entities"]) == 1 and len(d["entities"][0]["lines"]) == per_t.get(lt, 0)
                            for lt, _, d in rays), f"{base}/rays: one line per detection")
                steered = sum(1 for _, _, d in rays for ln in d["entities"][0]["lines"] if ln["color"]["a"] == 1.0)
                c.check(steered == sum(1 for r in drows if r["steered"] == "1"), f"{base}/rays: steered rays")
            if irs is not None:
                irows = ir_by[name]
                im = msgs.get(f"{base}/ir", [])
                c.check([lt for lt, _, _ in im] == [ns(r["t"]) for r in irows], f"{base}/ir: one message per ir.csv row")
                c.check(all(d["values"] == [int(r[f"ir{i}"]) for i in range(8)] for (_, _, d), r in zip(im, irows)),
                        f"{base}/ir: values = ir.csv")

        # the scene
        first = min(all_t) if all_t else 0
        walls = msgs.get("/scene/walls", [])
        c.check(len(walls) == 1 and walls[0][0] == first, "/scene/walls: one update at the first step")
        if walls and world is not None:
            segs = sum(len(w["segments"]) for w in world["walls"])
            ent = walls[0][2]["entities"][0]
            c.check(len(ent["cubes"]) == segs and len(ent["lines"]) == len(world["walls"]),
                    f"/scene/walls: {len(ent['cubes'])} boxes for {segs} segments")
        scene = msgs.get("/scene/robots", [])
        c.check(len(scene) == 1 and [e["frame_id"] for e in scene[0][2]["entities"]] == robots,
                "/scene/robots: one update, one entity per robot in its frame")

        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        wf = meta.get("wallfollow", {})
        c.check(wf.get("scenario") == summary.get("scenario"), f"metadata scenario {wf.get('scenario')!r}")
        c.check(wf.get("seed") == str(summary.get("seed")), f"metadata seed {wf.get('seed')!r}")
        c.check(json.loads(wf.get("summary.json", "null")) == summary, "metadata summary.json = summary.json")

    print(f"mcap: {c.passed} passed, {c.failed} failed")
    return 1 if c.failed else 0


if __name__ == "__main__":
    sys.exit(main())
