"""Pepper over NAOqi on loopback: control rate, getAngles latency, and agreement with the pybullet backend.

Sections (all by default; each can be run alone with --only):

- ``latency``: ``ALMotion.getAngles(12 arm joints, True)`` round trips to
  ``serve-pepper`` (a separate process, real time): median, 95th and 99th
  percentile, milliseconds.
- ``rate``: for ``--seconds`` (60), a NAOqi control loop paced at ALMotion's
  50 Hz on the wall clock (a deadline every 20 ms; each cycle a
  ``getAngles(names, True)`` and a ``setAngles(names, q, 0.1)``): cycles per
  second held, cycles that ended after their deadline; and the server's own
  control cycles per wall-clock second over the same minute.
- ``agreement``: the shipped Pepper policy's 300-frame episode (same seed)
  through the naoqi backend, against ``serve-pepper`` in real time and in
  lockstep, vs the pybullet backend: the largest joint-angle difference (rad).
- ``poses``: the pose evaluation (100 test poses, seed 2026, and the hurray
  pose) through NAOqi (lockstep server, in this process) vs directly.
- ``poses_real_time`` (not by default: about 12 minutes): the same through
  ``serve-pepper`` in real time, 0.05 s a frame.

The machine is named in the output (cores, CPU model, load average before and
after: the course machine is shared). Writes ``benchmarks/naoqi.json``.

    python benchmarks/naoqi.py
    python benchmarks/naoqi.py --only rate latency --seconds 60
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from mirrorlab.core.checkpoint import atomic_write_text
from mirrorlab.envs import make
from mirrorlab.envs.pepper import JOINTS, STAND_INIT
from mirrorlab.evaluation.still import evaluate_poses
from mirrorlab.naoqi import import_qi
from mirrorlab.naoqi.server import PepperServer
from mirrorlab.core.paths import DATA
from mirrorlab.learning.ppo import obs_to_tensors
from mirrorlab.learning.loaders import load_policy

ROOT = Path(__file__).resolve().parent.parent
POLICY = DATA / "pepper-random" / "best.pt"
SECTIONS = ("latency", "rate", "agreement", "poses", "poses_real_time")


def machine() -> dict:
    model = "unknown"
    try:
        found = re.search(r"^model name\s*:\s*(.+)$", Path("/proc/cpuinfo").read_text(), re.M)
        model = found.group(1).strip() if found else model
    except OSError:
        pass
    return {"cores": os.cpu_count(), "cpu_model": model, "load_average_1min": round(os.getloadavg()[0], 2)}


class ServedProcess:
    """``python -m mirrorlab serve-pepper`` on a free loopback port, real time (or ``--lockstep``)."""

    def __init__(self, *extra: str):
        self.p = subprocess.Popen([sys.executable, "-m", "mirrorlab", "serve-pepper", "--listen",
                                   "tcp://127.0.0.1:0", *extra], cwd=ROOT, stdout=subprocess.PIPE, text=True)
        line = self.p.stdout.readline()
        self.url = re.search(r"tcp://127\.0\.0\.1:\d+", line).group(0)

    def close(self) -> None:
        self.p.terminate()
        self.p.wait(timeout=10)


def latency(url: str, calls: int = 2000) -> dict:
    qi = import_qi()
    s = qi.Session()
    s.connect(url)
    motion = s.service("ALMotion")
    names = list(JOINTS)
    for _ in range(50):  # warm up
        motion.getAngles(names, True)
    times = []
    for _ in range(calls):
        t = time.perf_counter()
        motion.getAngles(names, True)
        times.append(time.perf_counter() - t)
    s.close()
    ms = np.array(times) * 1e3
    out = {"calls": calls, "median_ms": round(float(np.median(ms)), 3), "p95_ms": round(float(np.percentile(ms, 95)), 3),
           "p99_ms": round(float(np.percentile(ms, 99)), 3), "max_ms": round(float(ms.max()), 3)}
    print(f"getAngles round trip: median {out['median_ms']} ms, p95 {out['p95_ms']} ms, p99 {out['p99_ms']} ms "
          f"({calls} calls)")
    return out


def rate(url: str, seconds: float, hz: float = 50.0) -> dict:
    qi = import_qi()
    s = qi.Session()
    s.connect(url)
    motion, sim = s.service("ALMotion"), s.service("MirrorlabSimulation")
    names = list(JOINTS)
    motion.wakeUp()
    period = 1.0 / hz
    server_before = sim.controlStats()
    start = time.monotonic()
    deadline, cycles, late, k = start, 0, 0, 0
    while time.monotonic() - start < seconds:
        q = np.array(motion.getAngles(names, True))
        # a slow sway of the left shoulder around StandInit at 10 % speed
        target = np.array(STAND_INIT)
        target[0] += 0.3 * np.sin(2 * np.pi * 0.2 * k * period)
        motion.setAngles(names, target.tolist(), 0.1)
        cycles += 1
        k += 1
        deadline += period
        delay = deadline - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            late += 1
    elapsed = time.monotonic() - start
    server_after = sim.controlStats()
    s.close()
    server_hz = (server_after["control_cycles"] - server_before["control_cycles"]) / (
        server_after["wall_s"] - server_before["wall_s"])
    out = {"seconds": round(elapsed, 2), "target_hz": hz, "client_cycles": cycles,
           "client_hz": round(cycles / elapsed, 3), "client_late_cycles": late, "server_control_hz": round(server_hz, 3),
           "server_restarts_behind": int(server_after["late"]), "last_angle_read": round(float(q[0]), 4)}
    print(f"control loop over {elapsed:.1f} s: client {out['client_hz']} Hz of {hz:g} ({late} cycles late), "
          f"server control cycles {out['server_control_hz']} Hz")
    return out


def _episode(policy, frames: int, seed: int, **backend) -> np.ndarray:
    env = make("pepper", obs_keys=policy.obs_keys, episode_frames=frames, **backend)
    try:
        obs, _ = env.reset(seed=seed)
        qs = [obs["state"][:12].astype(np.float64)]
        for _ in range(frames):
            with torch.no_grad():
                a = policy.act(obs_to_tensors({k: v[None] for k, v in obs.items()}, policy.obs_keys, "cpu"), True)
            obs, *_ = env.step(a.numpy()[0])
            qs.append(obs["state"][:12].astype(np.float64))
        return np.array(qs)
    finally:
        env.close()


def agreement(policy, seeds=(7, 8, 9), frames: int = 300) -> dict:
    out = {"frames": frames, "seeds": list(seeds)}
    for mode, extra in (("real_time", ()), ("lockstep", ("--lockstep",))):
        server = ServedProcess(*extra)
        try:
            worst, took = [], []
            for seed in seeds:
                direct = _episode(policy, frames, seed)
                t = time.perf_counter()
                served = _episode(policy, frames, seed, backend="naoqi", url=server.url)
                took.append(time.perf_counter() - t)
                worst.append(float(np.abs(direct - served).max()))
        finally:
            server.close()
        out[mode] = {"max_abs_diff_rad": max(worst), "per_seed": worst,
                     "seconds_per_episode": round(statistics.median(took), 2)}
        print(f"{mode}: largest joint difference over {frames} frames, seeds {list(seeds)}: {max(worst):.3g} rad "
              f"({statistics.median(took):.1f} s an episode)")
    return out


def poses(policy, ckpt, n: int = 100, seed: int = 2026, real_time: bool = False) -> dict:
    out = {"seed": seed, "server": "serve-pepper process, real time" if real_time else "in this process, lockstep"}
    server = ServedProcess() if real_time else PepperServer("tcp://127.0.0.1:0", lockstep=True)
    try:
        naoqi = {"backend": "naoqi", "url": server.url}
        for pose_set, count in (("test", n), ("hurray", 1)):
            row = {}
            for name, extra in (("direct", {}), ("naoqi", naoqi)):
                t = time.perf_counter()
                r = evaluate_poses(policy, "pepper", {**ckpt["env_kwargs"], **extra}, poses=count, seed=seed,
                                   pose_set=pose_set, lanes=1)
                row[name] = {"reached": r.reached, "attempted": r.attempted,
                             "mean_frames_to_reach": r.summary()["mean_frames_to_reach"],
                             "seconds": round(time.perf_counter() - t, 1)}
                row[name]["frames_to_reach"] = r.frames_to_reach
            same = row["direct"]["frames_to_reach"] == row["naoqi"]["frames_to_reach"]
            for v in row.values():
                del v["frames_to_reach"]
            row["same_frames_to_reach_every_pose"] = same
            out[pose_set] = row
            print(f"{pose_set}: direct {row['direct']['reached']}/{count}, through NAOqi "
                  f"{row['naoqi']['reached']}/{count} (same frame for every pose: {same})")
    finally:
        server.close()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS[:-1]))
    ap.add_argument("--seconds", type=float, default=60.0, help="length of the control-rate run (60)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks" / "naoqi.json"),
                    help="where to write the report (sections not run keep their last numbers)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    path = Path(a.json)
    report = json.loads(path.read_text()) if path.exists() else {}
    report["machine"] = machine()
    print(f"machine: {report['machine']}")
    if {"latency", "rate"} & set(a.only):
        server = ServedProcess()
        try:
            if "latency" in a.only:
                report["latency"] = latency(server.url)
            if "rate" in a.only:
                report["rate"] = rate(server.url, a.seconds)
        finally:
            server.close()
    if {"agreement", "poses", "poses_real_time"} & set(a.only):
        policy, ckpt = load_policy(POLICY)
        if "agreement" in a.only:
            report["agreement"] = agreement(policy)
        if "poses" in a.only:
            report["poses"] = poses(policy, ckpt)
        if "poses_real_time" in a.only:
            report["poses_real_time"] = poses(policy, ckpt, real_time=True)
    report["machine"]["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    command = "python benchmarks/naoqi.py " + " ".join(sys.argv[1:])
    for section in a.only:  # sections run at different times keep their own command and load
        report[section]["command"] = command
        report[section]["load_average_1min"] = [report["machine"]["load_average_1min"],
                                                report["machine"]["load_average_1min_after"]]
    report.pop("command", None)
    atomic_write_text(path, json.dumps(report, indent=2) + "\n")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
