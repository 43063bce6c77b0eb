"""What the torso's bodies allow on the dance clips, without learning: the computed-torque ceiling
(:func:`mirrorlab.dance.ceiling.torso_ceiling`) against one frame behind, on the same path, for each body, path
and speed, and how like the human each path is. Prints a Markdown table (docs/dance.md holds its last run).

    python benchmarks/dance_ceilings.py [--cycles 2]
"""
from __future__ import annotations

import argparse
import os
from pathlib import Path

from mirrorlab.dance.ceiling import torso_ceiling
from mirrorlab.dance.perform import clip_sequence, retarget_loss
from mirrorlab.envs.humanoid_body import humanoid_body

CASES = (("thesis", (0.1, 0.25, 0.5, 1.0)), ("dance", (0.5, 1.0)))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cycles", type=int, default=2)
    a = p.parse_args(argv)
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), "unknown CPU") if Path("/proc/cpuinfo").exists() else "unknown CPU"
    print(f"{os.cpu_count()} cores, {cpu}; {a.cycles} cycles of each clip\n")
    print("| clip | torso | speed | path | its wrists from the human's, mm | ceiling: wrist mm | one frame behind: wrist mm | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for clip in ("dance_a", "dance_b"):
        for body, speeds in CASES:
            for speed in speeds:
                for path in ("frame-by-frame", "whole-clip"):
                    c = torso_ceiling(clip, speed, cycles=a.cycles, body=body, path=path)
                    like = retarget_loss(clip_sequence(clip, humanoid_body(body), speed, a.cycles, path=path)[1])
                    behind = c["one_frame_behind"]["wrist_error_mm"]
                    print(f"| {clip} | {body} | {speed}x | {path} | {like['wrist_mm']} | {c['wrist_error_mm']} | {behind} | "
                          f"{c['wrist_error_mm'] / behind:.2f} |", flush=True)


if __name__ == "__main__":
    main()
