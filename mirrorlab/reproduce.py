"""``make reproduce``: evaluate every shipped checkpoint and write the results.

Writes to ``figures/``:

- ``results.md`` and ``results.json``: thesis vs mirrorlab, row by row;
- ``<run>_training.png``: the shipped training log's curve;
- ``<run>_potential.png``: the potential per frame over the first poses (Figure 25's kind);
- ``<run>_frames.png``: agent and target side by side at the start and end of a pose.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from mirrorlab.errors import MirrorlabError
from mirrorlab.experiments import TABLE_8, Experiment


def pose_frames(policy, ckpt: dict, path: Path, seed: int, poses: int = 3) -> None:
    """A strip of render() pictures: for a few poses, the start and the frame the pose was held."""
    import cv2

    from mirrorlab import envs as mirror_envs
    from mirrorlab.ppo import act_on

    env = mirror_envs.make(ckpt["env"], obs_keys=policy.obs_keys, render_mode="rgb_array", render_size=200,
                           poses="test", **ckpt["env_kwargs"])
    rows = []
    try:
        for i in range(poses):
            obs, _ = env.reset(seed=seed + i)
            first = env.render()
            for _ in range(150):
                obs, *_ = env.step(act_on(policy, obs))
            rows.append(np.concatenate([first, np.full((first.shape[0], 12, 3), 255, np.uint8), env.render()], 1))
    finally:
        env.close()
    img = np.concatenate(rows, 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), img[:, :, ::-1])


def evaluate_experiment(exp: Experiment, data: Path, figures: Path, poses: int, seed: int) -> dict:
    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.plots import potential_plot, training_curve
    from mirrorlab.training import load_policy, read_log

    run = data / exp.name
    policy, ckpt = load_policy(run / "best.pt", expect={"env": exp.env, "approach": exp.approach})
    t0 = time.perf_counter()
    result = evaluate_poses(policy, exp.env, ckpt["env_kwargs"], poses=poses, seed=seed, targets=exp.targets,
                            progress=True)
    seconds = time.perf_counter() - t0
    rows = read_log(run / "log.csv") if (run / "log.csv").exists() else []
    if rows:
        training_curve(rows, figures / f"{exp.name}_training.png", title=f"{exp.title}: training")
    potential_plot(result, figures / f"{exp.name}_potential.png", title=f"{exp.title}: potential per pose")
    pose_frames(policy, ckpt, figures / f"{exp.name}_frames.png", seed=seed)
    return {
        "name": exp.name, "title": exp.title,
        "thesis": {"reached": exp.thesis_reached, "attempted": exp.thesis_attempted,
                   "rate": round(exp.thesis_rate, 4), "percent": exp.thesis_percent,
                   "frames": exp.thesis_frames},
        "mirrorlab": {**result.summary(), "trained_frames": ckpt["frames"], "eval_seconds": round(seconds, 1),
                      "checkpoint": str(run / "best.pt"), "command": ckpt["command"],
                      "git_commit": ckpt["git_commit"]},
    }


def results_markdown(results: list[dict], seed: int) -> str:
    lines = [
        "# Results: the thesis vs mirrorlab",
        "",
        f"Pose evaluation by the thesis code's protocol (Euclidean potential under 0.1 for 50 consecutive "
        f"frames, at most 300 frames per pose, agent reset at each target), on poses from the test pool, "
        f"evaluation seed {seed} (never used in training). Written by `make reproduce`.",
        "",
        "| experiment | thesis (Table 8) | thesis frames | mirrorlab | mirrorlab frames |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        t, m = r["thesis"], r["mirrorlab"]
        lines.append(f"| {r['title']} | {t['reached']}/{t['attempted']} ({t['percent']:.1f} %) | "
                     f"{t['frames']:,} | {m['reached']}/{m['attempted']} ({100 * m['success_rate']:.1f} %) | "
                     f"{m['trained_frames']:,} |")
    lines += ["", "Checkpoints and the commands that made them:", ""]
    for r in results:
        lines.append(f"- {r['name']}: `{r['mirrorlab']['command']}` (commit {r['mirrorlab']['git_commit']})")
    return "\n".join(lines) + "\n"


def reproduce(data: str | Path | None = None, figures: str | Path | None = None, poses: int = 100,
              seed: int = 2026) -> list[dict]:
    from mirrorlab.paths import DATA, FIGURES

    data, figures = Path(data or DATA), Path(figures or FIGURES)
    shipped = [e for e in TABLE_8 if (data / e.name / "best.pt").exists()]
    if not shipped:
        raise MirrorlabError(f"no shipped checkpoints under {data}/: expected {data}/{TABLE_8[0].name}/best.pt")
    results = []
    for exp in shipped:
        print(f"== {exp.title}")
        results.append(evaluate_experiment(exp, data, figures, poses, seed))
    figures.mkdir(parents=True, exist_ok=True)
    md = results_markdown(results, seed)
    (figures / "results.md").write_text(md)
    (figures / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print()
    print(md)
    print(f"wrote {figures}/results.md, results.json and the figures")
    return results
