"""Interop test: a real third-party e-puck2 WiFi client, PyPI `unifr-api-epuck`
1.3.11 (`unifr_api_epuck.epuck.epuck_wifi.WifiEpuck`), drives `wallfollow
fake-epuck SCENARIO --robot leader=tcp://127.0.0.1:PORT`.

It sets speeds, reads proximity, motor steps and battery, and runs its clean-up,
then checks against the fake's ground truth in --out:
- every sensor packet the client read equals, value for value, the one the fake
  logged as sent (sensors.csv; the k-th packet read is the k-th sent: TCP keeps
  the order, whether the client reads fresh or stale packets);
- those packets hold what the simulated robot sensed (trajectory.csv's ir_max is
  the maximum of the eight IR values; the step counters are the integral of the
  applied wheel speeds, 1000 steps a revolution);
- every speed the client set arrived as the steps/s the client computes
  (commands.csv), and the simulated robot drove at it (trajectory.csv's wheel
  speeds = steps/s x 2 pi / 1000 rad/s) and moved accordingly (the path is the
  exact differential-drive arcs, paper eq. (1)-(3), from the start pose);
- its clean-up sends zero speeds (ten or more, the last ones received) and closes:
  in real time the world goes on with the robot standing still, and a second
  client is served.

Two runs: --lockstep (one world step per sensor request: the reply to packet k
is what the world sensed at the start of step k, and the speeds of packet k + 1,
sent after that reply, drive step k; so the checks are exact per step) and real time (the WiFi firmware's streaming,
which this client reads one reply per call, so it reads stale packets).

The client hard-codes port 1000 (`WifiEpuck.__init__` sets `TCP_PORT = 1000` and
connects at once). As root on a free port 1000 the fake serves 1000 itself;
otherwise (`--port 0`, or not root) the fake takes a free port and the test
redirects the client's connect to it, a workaround in this test only.

Exit 0 if every check passed; the last line is `interop: N passed, M failed`.
Run by ci/interop-test.sh (which makes the venv); see docs/robots.md.
"""

import argparse
import csv
import math
import os
import re
import signal
import socket
import subprocess
import sys
import time
import tomllib
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import stub_heavy  # noqa: E402  (installs the import hook before the client is imported)

from unifr_api_epuck.epuck import epuck_wifi  # noqa: E402

CLIENT_PORT = 1000
# The client's speed scale (unifr_api_epuck/epuck/epuck.py): set_speed takes
# "rad/s" bounded to +-MAX_SPEED and sends value * MAX_SPEED_IRL / MAX_SPEED
# steps/s, truncated towards zero.
STEPS_PER_REV = 1000.0
# The simulator's e-puck defaults (crates/sim/src/spec.rs), unless the scenario
# sets robots.body / motor_gain.
WHEEL_RADIUS_M = 0.0205
AXLE_M = 0.053

RESULTS = []


def check(name, ok, detail=""):
    RESULTS.append((name, bool(ok)))
    print(("ok   " if ok else "FAIL ") + name + ("" if ok or not detail else ": " + str(detail)), flush=True)
    return bool(ok)


def client_steps_s(robot, v):
    """The steps/s the client puts on the wire for set_speed(v)."""
    return int(min(max(v, -robot.MAX_SPEED), robot.MAX_SPEED) * robot.MAX_SPEED_IRL / robot.MAX_SPEED)


def wrap16(x):
    return (x + 32768) % 65536 - 32768


def read_csv(path, **match):
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if all(r[k] == v for k, v in match.items())]


class Fake:
    """`wallfollow fake-epuck` in a child process; stopped with SIGINT."""

    def __init__(self, wallfollow, scenario, out, port, lockstep):
        cmd = [wallfollow, "fake-epuck", str(scenario), "--robot", f"leader=tcp://127.0.0.1:{port}",
               "--out", str(out), "--no-plots"]
        if lockstep:
            cmd.append("--lockstep")
        print("$ " + " ".join(cmd), flush=True)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline().strip()
        prefix = "leader listening on tcp://127.0.0.1:"
        if not line.startswith(prefix):
            self.proc.kill()
            _, err = self.proc.communicate(timeout=10)
            raise SystemExit(f"fake-epuck did not start: {line!r} {err.strip()!r}")
        self.port = int(line[len(prefix):])
        self.stdout = ""

    def stop(self):
        self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        self.stdout = out
        check("fake-epuck exits 0 on SIGINT", self.proc.returncode == 0, f"{self.proc.returncode} {err.strip()}")
        m = re.search(r"leader: (\d+) malformed inputs, (\d+) WiFi commands dropped", out)
        check("fake-epuck counted no malformed input (every byte the client sent parsed)",
              m and m.group(1) == "0", out.strip())
        self.dropped = int(m.group(2)) if m else None

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def point_client_at(port):
    """Makes the client's fixed port 1000 reach `port` (a no-op for 1000)."""
    if port == CLIENT_PORT:
        epuck_wifi.socket = socket
        return

    class Redirected(socket.socket):
        def connect(self, address):
            host, p = address
            super().connect((host, port if p == CLIENT_PORT else p))

    shim = types.ModuleType("socket")
    shim.__dict__.update({k: v for k, v in socket.__dict__.items() if not k.startswith("__")})
    shim.socket = Redirected
    epuck_wifi.socket = shim


def read_all(robot):
    return {"prox": robot.get_prox(), "steps": robot.get_motors_steps(), "battery": robot.get_battery_level()}


def clean_up(robot, name):
    try:
        robot.clean_up()
    except SystemExit as e:
        check(f"{name}: clean_up() ends with sys.exit(0)", e.code in (0, None), e.code)
    else:
        check(f"{name}: clean_up() ends with sys.exit(0)", False, "it returned")


def body_of(scenario):
    data = tomllib.loads(Path(scenario).read_text())
    r = next(r for r in data["robots"] if r["name"] == "leader")
    body = r.get("body", {})
    return body.get("wheel_radius_m", WHEEL_RADIUS_M), body.get("axle_m", AXLE_M), r.get("motor_gain", [1.0, 1.0])


def arc(x, y, th, left, right, dt, rw, axle):
    """Paper eq. (1)-(3) integrated exactly over dt for constant wheel speeds."""
    v = rw * (left + right) / 2.0
    w = rw * (right - left) / axle
    if abs(w) < 1e-12:
        return x + v * dt * math.cos(th), y + v * dt * math.sin(th), th
    th2 = th + w * dt
    return x + v / w * (math.sin(th2) - math.sin(th)), y - v / w * (math.cos(th2) - math.cos(th)), th2


def ang_diff(a, b):
    return (a - b + math.pi) % (2 * math.pi) - math.pi


def check_reads(name, reads, sent):
    """The client's reads are the first len(reads) packets sent, value for value."""
    check(f"{name}: the fake logged every packet the client read ({len(reads)} read, {len(sent)} sent)",
          len(sent) >= len(reads), (len(reads), len(sent)))
    bad = []
    for k, (got, row) in enumerate(zip(reads, sent)):
        want = {"prox": [int(row[f"prox{i}"]) for i in range(8)],
                "steps": [int(row["left_steps"]), int(row["right_steps"])],
                "battery": int(row["battery_raw"])}
        if got != want:
            bad.append((k, got, want))
    check(f"{name}: get_prox/get_motors_steps/get_battery_level equal the packets sent", not bad, bad[:3])
    check(f"{name}: the packets carry IR readings (not all zero)", any(max(r["prox"]) > 0 for r in reads))


def lockstep_run(args, out):
    fake = Fake(args.wallfollow, args.scenario, out, args.port, lockstep=True)
    try:
        point_client_at(fake.port)
        robot = epuck_wifi.WifiEpuck("127.0.0.1")  # sends the first 0x80 packet, reads the reply
        reads = [read_all(robot)]
        sent_speeds = [(0, 0)]
        robot.init_sensors()
        # forward, turn left in place, past the client's bound (clamped), back, a curve
        plan = [(2.0, 2.0)] * 10 + [(-1.5, 1.5)] * 8 + [(9.0, 3.0)] * 5 + [(-2.5, -2.5)] * 5 + [(0.7, -0.35)] * 4
        for left, right in plan:
            robot.set_speed(left, right)
            robot.go_on()
            reads.append(read_all(robot))
            sent_speeds.append((client_steps_s(robot, left), client_steps_s(robot, right)))
        clean_up(robot, "lockstep")
    finally:
        if fake.proc.poll() is None:
            fake.stop()
        fake.kill()

    sent = read_csv(out / "sensors.csv", robot="leader", link="wifi")
    commands = read_csv(out / "commands.csv", robot="leader", command="wifi")
    traj = read_csv(out / "trajectory.csv", robot="leader")
    check("lockstep: no command dropped (one reply per packet)", fake.dropped == 0, fake.dropped)
    check_reads("lockstep", reads, sent)
    check("lockstep: battery is the fake's 3800", reads[0]["battery"] == 3800, reads[0]["battery"])
    first = reads[0]["prox"]
    check("lockstep: the sensors are in the client's order (the wall on the right is seen by its PROX_RIGHT_SIDE)",
          first[robot.PROX_RIGHT_SIDE] == max(first) and first[robot.PROX_RIGHT_SIDE] > first[robot.PROX_LEFT_SIDE] + 50,
          first)
    check("lockstep: packet k is what the world sensed at the start of step k (k steps done)",
          all(int(r["step"]) == k for k, r in enumerate(sent)), [r["step"] for r in sent[:5]])

    n = len(sent_speeds)
    got = [(int(c["left_steps_s"]), int(c["right_steps_s"])) for c in commands]
    check("lockstep: every speed set arrived as the client's steps/s, in order", got[:n] == sent_speeds,
          list(zip(got[:n], sent_speeds))[:5])
    check("lockstep: the client bounds 9 'rad/s' to 800 steps/s", (800, 318) in got[:n])
    tail = got[n:]
    check(f"lockstep: clean-up sent zero speeds ({len(tail)} commands, >= 10) and nothing else",
          len(tail) >= 10 and all(c == (0, 0) for c in tail), tail[:5])

    rw, axle, gain = body_of(args.scenario)
    dt = float(json_get(out / "summary.json", "dt_s"))
    check("lockstep: one trajectory row per sensor request", len(traj) == len(sent), (len(traj), len(sent)))
    ir_bad = [k for k, (t, s) in enumerate(zip(traj, sent)) if int(t["ir_max"]) != max(int(s[f"prox{i}"]) for i in range(8))]
    check("lockstep: the IR values sent are the simulated robot's (max = trajectory ir_max)", not ir_bad, ir_bad[:5])
    per_rad = STEPS_PER_REV / (2 * math.pi)
    wheel_bad, pose_bad, steps_bad = [], [], []
    acc = [0.0, 0.0]
    x, y, th = float(traj[0]["x"]), float(traj[0]["y"]), float(traj[0]["theta"])
    for k, (t, s) in enumerate(zip(traj, sent)):
        # step k moves with the speeds sent after reply k (packet k + 1; after
        # the last reply, the clean-up's zeros)
        cl, cr = sent_speeds[k + 1] if k + 1 < len(sent_speeds) else (0, 0)
        wl, wr = cl / per_rad, cr / per_rad
        if abs(float(t["left_rad_s"]) - wl) > 6e-5 or abs(float(t["right_rad_s"]) - wr) > 6e-5 or t["mode"] != "link":
            wheel_bad.append((k, t["left_rad_s"], t["right_rad_s"], wl, wr))
        # packet k: the steps of steps 0 .. k - 1
        if [int(s["left_steps"]), int(s["right_steps"])] != [wrap16(round(a)) for a in acc]:
            steps_bad.append((k, s["left_steps"], s["right_steps"], acc[:]))
        acc[0] += wl * gain[0] * dt * per_rad
        acc[1] += wr * gain[1] * dt * per_rad
        if k > 0:
            x, y, th = arc(x, y, th, wl * gain[0], wr * gain[1], dt, rw, axle)
            if (abs(float(t["x"]) - x) > 2e-5 or abs(float(t["y"]) - y) > 2e-5
                    or abs(ang_diff(float(t["theta"]), th)) > 2e-5):
                pose_bad.append((k, t["x"], t["y"], t["theta"], x, y, th))
    check("lockstep: the simulated wheels turned at the speeds set (steps/s x 2pi/1000 rad/s)", not wheel_bad, wheel_bad[:3])
    check("lockstep: the motor steps sent are the integral of the wheel speeds", not steps_bad, steps_bad[:3])
    check("lockstep: the pose moved as commanded (exact arcs from the start, eq. (1)-(3))", not pose_bad, pose_bad[:3])
    moved = math.hypot(float(traj[-1]["x"]) - float(traj[0]["x"]), float(traj[-1]["y"]) - float(traj[0]["y"]))
    check(f"lockstep: the robot moved ({moved * 100:.1f} cm) without contact",
          moved > 0.01 and all(t["contacts"] == "0" for t in traj), moved)


def json_get(path, key):
    import json

    return json.loads(Path(path).read_text())[key]


def realtime_run(args, out):
    fake = Fake(args.wallfollow, args.scenario, out, args.port, lockstep=False)
    try:
        point_client_at(fake.port)
        robot = epuck_wifi.WifiEpuck("127.0.0.1")
        reads = [read_all(robot)]
        robot.init_sensors()
        # (left, right, seconds, pause between calls): first faster than the
        # stream (every reply read as it comes), then slower (replies pile up in
        # the socket and the client reads them late, in order)
        phases = [(3.0, 3.0, 0.6, 0.005), (-2.0, 2.0, 0.5, 0.05)]
        for left, right, secs, pause in phases:
            robot.set_speed(left, right)
            end = time.monotonic() + secs
            while time.monotonic() < end:
                robot.go_on()
                reads.append(read_all(robot))
                time.sleep(pause)
        cleanup_started = time.monotonic()
        clean_up(robot, "real time")  # ten zero-speed packets, then go_on for 1 s, then close
        check("real time: clean-up took about a second", 0.9 < time.monotonic() - cleanup_started < 10)
        # the robot serves the next client; its wheels kept the last speeds (zero)
        again = epuck_wifi.WifiEpuck("127.0.0.1")
        second = [read_all(again)]
        for _ in range(5):
            again.go_on()
            second.append(read_all(again))
            time.sleep(0.02)
        clean_up(again, "real time, second client")
        time.sleep(0.3)
    finally:
        if fake.proc.poll() is None:
            fake.stop()
        fake.kill()

    sent = read_csv(out / "sensors.csv", robot="leader", link="wifi")
    commands = read_csv(out / "commands.csv", robot="leader", command="wifi")
    traj = read_csv(out / "trajectory.csv", robot="leader")
    # While it drains late replies the client sends faster than the stream: the
    # firmware's backlog rule (5 queued, keep the newest) may drop some of its
    # clean-up's zero speeds; the newest, zero, is kept.
    print(f"     real time: {fake.dropped} commands dropped by the backlog rule", flush=True)
    check_reads("real time", reads, sent)
    as_sent = [{"prox": [int(r[f"prox{i}"]) for i in range(8)], "steps": [int(r["left_steps"]), int(r["right_steps"])],
                "battery": int(r["battery_raw"])} for r in sent]
    check("real time: a second client is served after the first closed, its reads among the packets sent",
          all(r in as_sent[len(reads):] for r in second), second[:2])
    check("real time: the second client reads still step counters (the robot stood)",
          len({tuple(r["steps"]) for r in second}) == 1, [r["steps"] for r in second])
    check("real time: the fake streamed more packets than the client read (one per call, late when slow)",
          len(sent) > len(reads), (len(sent), len(reads)))
    speeds = [(client_steps_s(robot, p[0]), client_steps_s(robot, p[1])) for p in phases]
    got = [(int(c["left_steps_s"]), int(c["right_steps_s"])) for c in commands]
    check("real time: the commands arrived in order (zero, then each phase's speeds, then zero)",
          compress(got) == [(0, 0)] + speeds + [(0, 0)], compress(got))
    zeros_from = max(i for i, c in enumerate(got) if c != (0, 0)) + 1
    check("real time: clean-up sent ten or more zero speeds last", len(got) - zeros_from >= 10, len(got) - zeros_from)

    per_rad = STEPS_PER_REV / (2 * math.pi)
    allowed = [(0.0, 0.0)] + [(sl / per_rad, sr / per_rad) for sl, sr in speeds]
    odd = [(t["t"], t["left_rad_s"], t["right_rad_s"]) for t in traj
           if not any(abs(float(t["left_rad_s"]) - a) < 6e-5 and abs(float(t["right_rad_s"]) - b) < 6e-5 for a, b in allowed)]
    check("real time: the simulated wheels only ever turned at speeds the client set", not odd, odd[:3])
    fwd = [t for t in traj if abs(float(t["left_rad_s"]) - allowed[1][0]) < 6e-5]
    check("real time: the robot drove forward at the first speed",
          len(fwd) > 2 and float(fwd[-1]["x"]) - float(fwd[0]["x"]) > 0.0, (len(fwd),))
    stop_step = int(commands[zeros_from]["step"])
    after = traj[stop_step + 2:]
    check(f"real time: after the clean-up's zero speeds (step {stop_step}) the robot stood still for "
          f"{len(after)} steps (the world ran on)",
          len(after) > 10 and all(float(t["left_rad_s"]) == 0.0 == float(t["right_rad_s"]) for t in after)
          and len({(t["x"], t["y"], t["theta"]) for t in after}) == 1, len(after))


def port_free(port):
    with socket.socket() as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def compress(seq):
    out = []
    for s in seq:
        if not out or out[-1] != s:
            out.append(s)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--wallfollow", required=True, help="the wallfollow binary")
    ap.add_argument("--scenario", required=True, type=Path)
    ap.add_argument("--work", required=True, type=Path, help="directory for the fake's outputs")
    ap.add_argument("--port", type=int, default=CLIENT_PORT if os.geteuid() == 0 else 0,
                    help="the fake's port (default 1000 as root, else a free one; the client is redirected)")
    args = ap.parse_args()
    if args.port == CLIENT_PORT and not port_free(CLIENT_PORT):
        print(f"port {CLIENT_PORT} is taken: the fake takes a free port, the client is redirected", flush=True)
        args.port = 0
    check("the heavy modules are stubs and numpy is real",
          set(stub_heavy.stubbed_loaded()) >= {"torch", "cv2"} and type(sys.modules["numpy"]).__name__ == "module",
          stub_heavy.stubbed_loaded())
    started = time.monotonic()
    for name, run in (("lockstep", lockstep_run), ("realtime", realtime_run)):
        out = args.work / name
        out.mkdir(parents=True, exist_ok=True)
        run(args, out)
    failed = sum(1 for _, ok in RESULTS if not ok)
    print(f"({time.monotonic() - started:.1f} s)")
    print(f"interop: {len(RESULTS) - failed} passed, {failed} failed")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
