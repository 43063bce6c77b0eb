"""Pose-evaluation speed of a pixel policy: what lanes and the float64 shortcuts save.

Evaluates one shipped checkpoint (default: the semi-modular row's) exactly (float64) on the same
poses five ways, alternating for ``--rounds`` rounds on this machine in this run, one torch thread:

- ``one at a time``: ``lanes=1``, torch's own convolutions, the target convolved every frame;
- ``lanes, torch convolutions``: :data:`~mirrorlab.evaluation.still.PIXEL_LANES` poses side by side, the
  convolutions as before;
- ``lanes, dense shortcuts``: the wide float64 convolutions as one matrix product
  (:func:`mirrorlab.learning.understanding.im2col_conv2d`) and each target's part of the first convolution kept
  while its pose is tried (``PixelPolicyNet.target_memo``);
- ``lanes, background skipped``: those shortcuts, and every convolution computed only where its window sees
  more than the background (:mod:`mirrorlab.learning.plain_regions`);
- ``lanes, unchanged windows copied``: the default: that, and each frame copies from the pose's previous frame
  every window whose pixels did not change (:class:`mirrorlab.learning.plain_regions.FrameMemo`).

It reports the median seconds of each, the ratios, and whether all five reached every pose at the
same frame (they must: these change the work, not the protocol).

    python benchmarks/evaluation.py
    python benchmarks/evaluation.py --checkpoint data/reacher-combined/best.pt --poses 50
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import time
from unittest import mock

import torch

from mirrorlab.learning import networks

from mirrorlab.learning import understanding
from mirrorlab.evaluation import still
from mirrorlab.evaluation.still import PIXEL_LANES, evaluate_poses
from mirrorlab.learning.loaders import load_policy
from mirrorlab.core.paths import DATA


def _float_pictures(pixel_features):
    """``PixelPolicyNet.pixel_features`` fed float pictures, the same numbers uint8 ones are read as: the dense
    path, which skips no background."""
    def dense(self, obs):
        return pixel_features(self, {**obs, "image": understanding.to_float_image(obs["image"], torch.float64),
                                     "target_image": understanding.to_float_image(obs["target_image"], torch.float64)})
    return dense


@contextlib.contextmanager
def dense_shortcuts():
    """The dense float64 convolutions with their shortcuts (im2col, the target part kept), no background skipped."""
    with mock.patch.object(networks.PixelPolicyNet, "pixel_features",
                           _float_pictures(networks.PixelPolicyNet.pixel_features)):
        yield


@contextlib.contextmanager
def torch_convolutions():
    """The evaluation as it was before the shortcuts: every layer torch's, no target part kept."""
    plain = lambda layers, x: layers(x)  # noqa: E731
    with dense_shortcuts(), mock.patch.object(networks, "run_convs", plain), \
            mock.patch.object(understanding, "run_convs", plain), \
            mock.patch.object(networks.PixelPolicyNet, "_target_parts",
                              lambda self, target, ids, parts, split, join: parts(target)):
        yield


@contextlib.contextmanager
def no_frame_memo():
    """The background skipped, every window that sees more than it computed at every frame."""
    with mock.patch.object(still, "FrameMemo", lambda: None):
        yield


VARIANTS = {"one at a time": (1, torch_convolutions), "lanes, torch convolutions": (PIXEL_LANES, torch_convolutions),
            "lanes, dense shortcuts": (PIXEL_LANES, dense_shortcuts),
            "lanes, background skipped": (PIXEL_LANES, no_frame_memo),
            "lanes, unchanged windows copied": (PIXEL_LANES, contextlib.nullcontext)}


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
    times: dict[str, list[float]] = {name: [] for name in VARIANTS}
    outcomes = {}
    for _ in range(a.rounds):
        for name, (lanes, context) in VARIANTS.items():
            with context():
                t = time.perf_counter()
                r = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=a.poses, seed=a.seed, lanes=lanes)
                times[name].append(time.perf_counter() - t)
            outcomes[name] = (r.frames_to_reach, r.traces)
    median = {name: statistics.median(t) for name, t in times.items()}
    same = all(o == outcomes["one at a time"] for o in outcomes.values())
    base = median["one at a time"]
    print(f"{a.checkpoint}: {a.poses} poses, seed {a.seed}, exact (float64), median of {a.rounds} rounds")
    for name, s in median.items():
        print(f"  {name:32s} {s:7.1f} s   ({base / s:.2f}x the first)")
    print(f"  the dense shortcuts against torch's convolutions in lanes: "
          f"{median['lanes, torch convolutions'] / median['lanes, dense shortcuts']:.2f}x faster")
    print(f"  the background skipped against the dense shortcuts: "
          f"{median['lanes, dense shortcuts'] / median['lanes, background skipped']:.2f}x faster")
    print(f"  the unchanged windows copied against the background skipped: "
          f"{median['lanes, background skipped'] / median['lanes, unchanged windows copied']:.2f}x faster")
    print(f"  the same potential at every frame of every pose: {same}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"checkpoint": os.path.relpath(a.checkpoint), "poses": a.poses, "seed": a.seed,
                       "rounds": a.rounds, "lanes": PIXEL_LANES, "seconds": {k: round(v, 2) for k, v in median.items()},
                       "speedup_lanes": round(base / median["lanes, torch convolutions"], 2),
                       "speedup_shortcuts": round(median["lanes, torch convolutions"] / median["lanes, dense shortcuts"], 2),
                       "speedup_background": round(median["lanes, dense shortcuts"] / median["lanes, background skipped"],
                                                   2),
                       "speedup_frame_memo": round(median["lanes, background skipped"]
                                                   / median["lanes, unchanged windows copied"], 2),
                       "same_potentials": same}, f, indent=2)
    if not same:
        raise SystemExit("the variants reached different poses or potentials")


if __name__ == "__main__":
    main()
