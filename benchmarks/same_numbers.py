"""Does a change of the code change any number? Short runs of every kind a recipe uses, under two commits.

A refactor of the training code should leave every retrained result as it was. This runs, under the
checkout's code and under a base commit (in a temporary git worktree), the same short training runs:

- ``modular``: the reacher's modular recipe (gamma 0.99, 200-frame training episodes, missed targets retried);
- ``semi``: the semi-modular graft, kickstarted by the modular policy;
- ``combined``: the combined graft through the target reader, with the teacher and the auxiliary read-out;
- ``hteacher`` / ``humanoid``: a humanoid policy on joint angles, and the key-point policy the torso's
  computed-torque controller teaches;
- ``pepper``: Pepper with the mean zero at the target;
- ``thesis``: the thesis preset,

2,048-4,096 frames each; and ``understand`` / ``reader``: a small dataset and the understanding network or the
target reader trained on it. Seed 3, one thread, and compares the two: every weight of last.pt and best.pt, the
frames, the periodic tests' scores, and every column of log.csv but the timings. It needs the shipped
checkpoints the grafts start from (``data/``). About 2 CPU-minutes per commit.

    python benchmarks/same_numbers.py --base HEAD~1            # prints "the same numbers" or each difference
    python benchmarks/same_numbers.py --base main --only modular pepper
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = Path.cwd() / "data"
"""the data/ of the tree the cases run in (each run's working folder): base and checkout each read their own"""
REACHER_POLICY = dict(gamma=0.99, train_episode_frames=200, retry_missed=0.8)
PIXEL = dict(epochs=5, gamma=0.99, retry_missed=0.5, lr=5e-5, teacher_coef=1.0, best_by="poses", test_poses=4)
BASE = dict(vector="sync", test_every=2048, test_episodes=1, test_poses=4)
CASES = {
    "modular": dict(env="reacher", approach="modular", frames=4096, overrides={**BASE, **REACHER_POLICY}),
    "semi": dict(env="reacher", approach="semi-modular", frames=2048,
                 overrides={**BASE, **PIXEL, "init_policy": f"{DATA}/reacher-modular/last.pt",
                            "teacher": f"{DATA}/reacher-modular/last.pt"}),
    "combined": dict(env="reacher", approach="combined", frames=2048,
                     overrides={**BASE, **PIXEL, "init_policy": f"{DATA}/reacher-modular/last.pt",
                                "init_pixels": f"{DATA}/reacher-target-reader/best.pt",
                                "teacher": f"{DATA}/reacher-modular/last.pt"}),
    "hteacher": dict(env="humanoid", approach="modular", frames=2048, features="joint_angles",
                     overrides={**BASE, "best_by": "poses"}),
    "humanoid": dict(env="humanoid", approach="modular", frames=2048,
                     overrides={**BASE, "teacher_coef": 10.0, "best_by": "poses",
                                "teacher": "computed-torque"}),
    "pepper": dict(env="pepper", approach="modular", frames=2048,
                   overrides={**BASE, "zero_at_target": True, "best_by": "poses"}),
    "thesis": dict(env="reacher", approach="modular", preset="thesis", frames=2048,
                   overrides={**BASE, "rollout_steps": 256}),
}
UNDERSTANDING = {"understand": "understanding", "reader": "pixels"}
"""the supervised kinds: a small dataset of the agent's own pictures (2,000 + 500, seed 3), then the understanding
network (``understand``) or the pixel target reader (``reader``) trained on it, 2 annealed epochs"""
TIMINGS = {"time_s", "cpu_s", "steps_per_s"}


def run_cases(out: Path, names: list[str]) -> None:
    """Train each case into ``out/<case>`` with the mirrorlab on ``sys.path`` (this process's)."""
    import torch

    try:
        from mirrorlab.training.loop import train
    except ImportError:  # a base commit from before the subpackages, where train lives in mirrorlab.training
        from mirrorlab.training import train

    try:
        from mirrorlab.training.dataset import make_dataset
        from mirrorlab.training.understanding_training import train_understanding
    except ImportError:  # before the subpackages
        from mirrorlab.dataset import make_dataset
        from mirrorlab.understanding_training import train_understanding

    torch.set_num_threads(1)
    for name in names:
        folder = out / name
        shutil.rmtree(folder, ignore_errors=True)
        if name in UNDERSTANDING:
            dataset = make_dataset("reacher", folder / "dataset", train=2000, val=500, seed=3, workers=1,
                                   progress=False)
            train_understanding(dataset, folder, epochs=2, batch=256, lr=1e-3, seed=3, progress=False,
                                command="benchmarks/same_numbers.py", network=UNDERSTANDING[name], anneal=True)
        else:
            kw = {"preset": "tuned", **CASES[name]}
            train(seed=3, out=folder, progress=False, command="benchmarks/same_numbers.py", **kw)
        print(f"  {name}", flush=True)


def differences(a: Path, b: Path, names: list[str]) -> list[str]:
    """What differs between the runs under ``a`` and ``b`` (empty: the same numbers)."""
    import torch

    found = []
    for name in names:
        for f in ("last.pt", "best.pt"):
            if not (a / name / f).exists() and not (b / name / f).exists():
                continue
            x, y = (torch.load(d / name / f, weights_only=True) for d in (a, b))
            weights = "policy" if "policy" in x else "network"
            px, py = x[weights], y[weights]
            if set(px) != set(py):
                found.append(f"{name}/{f}: other weights ({sorted(set(px) ^ set(py))[:3]})")
            else:
                found += [f"{name}/{f}: {k} differs" for k in px if not torch.equal(px[k], py[k])][:3]
            found += [f"{name}/{f}: {k} {x.get(k)} != {y.get(k)}" for k in
                      ("frames", "updates", "test_score", "test_poses_reached", "epoch", "best_val_mse")
                      if x.get(k) != y.get(k)]
        if (a / name / "dataset").exists():  # the pictures and poses themselves, byte for byte
            found += [f"{name}/dataset/{f.name} differs" for f in sorted((a / name / "dataset").glob("*.npy"))
                      if f.read_bytes() != (b / name / "dataset" / f.name).read_bytes()]
        rows = [list(csv.DictReader(open(d / name / "log.csv"))) for d in (a, b)]
        if len(rows[0]) != len(rows[1]):
            found.append(f"{name}/log.csv: {len(rows[0])} rows against {len(rows[1])}")
        for i, (r, s) in enumerate(zip(*rows)):
            found += [f"{name}/log.csv row {i}: {k} {r[k]} != {s.get(k)}" for k in r
                      if k not in TIMINGS and r[k] != s.get(k)]
    return found


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--base", required=True, help="the git commit to compare the checkout's code with")
    p.add_argument("--only", nargs="+", choices=sorted([*CASES, *UNDERSTANDING]),
                   default=sorted([*CASES, *UNDERSTANDING]))
    p.add_argument("--out", type=Path, default=None, help="where the runs go (default: a temporary folder)")
    p.add_argument("--_run", type=Path, help=argparse.SUPPRESS)  # internal: train the cases into this folder
    a = p.parse_args()
    if a._run:
        run_cases(a._run, a.only)
        return 0
    out = a.out or Path(tempfile.mkdtemp(prefix="same-numbers-"))
    tree = Path(tempfile.mkdtemp(prefix="same-numbers-base-")) / "base"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), a.base], cwd=ROOT, check=True,
                   capture_output=True)
    try:
        for label, code in (("base", tree), ("checkout", ROOT)):
            print(f"{label} ({code}):", flush=True)
            env = {**os.environ, "PYTHONPATH": str(code), "OMP_NUM_THREADS": "1", "MIRRORLAB_BF16": "0"}
            subprocess.run([sys.executable, str(Path(__file__).resolve()), "--base", a.base, "--only", *a.only,
                            "--_run", str(out / label)], cwd=code, env=env, check=True)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, capture_output=True)
    found = differences(out / "base", out / "checkout", a.only)
    print("\n".join(found) if found else f"the same numbers: {', '.join(a.only)} (runs in {out})")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
