"""Pose-evaluation speed: a pixel policy's poses one at a time vs side by side (lanes).

Evaluates one shipped checkpoint (default: the semi-modular row's) on the same
poses with ``lanes=1`` and with the default lanes, alternating for ``--rounds``
rounds on this machine in this run, one torch thread; reports the median
seconds of each, the ratio, and whether both reached every pose at the same
frame (they must: the lanes change the batching, not the protocol).

    python benchmarks/evaluation.py
    python benchmarks/evaluation.py --checkpoint data/reacher-combined/best.pt --poses 50
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import torch

from mirrorlab.evaluation import PIXEL_LANES, evaluate_poses
from mirrorlab.paths import DATA
from mirrorlab.loaders import load_policy


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=str(DATA / "reacher-semi-modular" / "best.pt"))
    p.add_argument("--poses", type=int, default=40)
    p.add_argument("--seed", type=int, default=2026)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--json", help="also write the numbers to this file")
    a = p.parse_args()
    torch.set_num_threads(1)
    policy, ckpt = load_policy(a.checkpoint)
    times: dict[int, list[float]] = {1: [], PIXEL_LANES: []}
    outcomes = {}
    for _ in range(a.rounds):
        for lanes in times:
            t = time.perf_counter()
            r = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=a.poses, seed=a.seed, lanes=lanes)
            times[lanes].append(time.perf_counter() - t)
            outcomes[lanes] = r.frames_to_reach
    one, many = (statistics.median(times[k]) for k in times)
    same = outcomes[1] == outcomes[PIXEL_LANES]
    print(f"{a.checkpoint}: {a.poses} poses, seed {a.seed}, median of {a.rounds} rounds")
    print(f"  one pose at a time   {one:7.1f} s")
    print(f"  {PIXEL_LANES} lanes             {many:7.1f} s   ({one / many:.2f}x faster)")
    print(f"  same frames to reach for every pose: {same}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"checkpoint": os.path.relpath(a.checkpoint), "poses": a.poses, "seed": a.seed, "rounds": a.rounds,
                       "seconds_one_at_a_time": round(one, 2), "seconds_lanes": round(many, 2),
                       "lanes": PIXEL_LANES, "speedup": round(one / many, 2), "same_frames_to_reach": same},
                      f, indent=2)
    if not same:
        raise SystemExit("the lanes reached different poses from the one-at-a-time loop")


if __name__ == "__main__":
    main()
