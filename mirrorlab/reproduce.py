"""``make reproduce``: evaluate every shipped checkpoint and write the results.

Writes to ``figures/``:

- ``results.md`` and ``results.json``: thesis vs mirrorlab, row by row;
- ``<run>_training.png``: the shipped training log's curve;
- ``<run>_potential.png``: the potential per frame over the first poses (Figure 25's kind);
- ``<run>_frames.png``: agent and target side by side at the start and end of a pose;
- ``<run>_episode.gif``: one pose, frame by frame (the thesis's videos, Tables 7 and 9);
- ``reacher-tracking_episode.gif``: the still-target and the tracking policy on one moving target (Table 10).
"""
from __future__ import annotations

import json
import multiprocessing
import time
from pathlib import Path

import numpy as np

from mirrorlab.checkpoint import atomic_write_text
from mirrorlab.errors import MirrorlabError
from mirrorlab.experiments import CHECKPOINT_NOTE, TABLE_6, TABLE_7, TABLE_8, Experiment, RewardRun
from mirrorlab.paths import in_repo


def pose_frames(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", poses: int = 3) -> None:
    """A strip of render() pictures: for a few poses, the start and the frame 150 frames later."""
    import cv2

    from mirrorlab.evaluation import make_test_env
    from mirrorlab.ppo import act_on

    env = make_test_env(policy, ckpt["env"], ckpt["env_kwargs"], targets, render_mode="rgb_array", render_size=200,
                        poses="test")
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


def episode_gif(policy, ckpt: dict, path: Path, seed: int, targets: str = "ground-truth", frames: int = 150,
                every: int = 3, size: int = 140) -> None:
    """An animated GIF of one test pose: agent and mirror side by side, every ``every``-th of ``frames`` frames
    (at the env's own pace: 0.0165 s frames play at 0.05 s for ``every=3``)."""
    from PIL import Image

    from mirrorlab.evaluation import make_test_env
    from mirrorlab.ppo import act_on

    env = make_test_env(policy, ckpt["env"], ckpt["env_kwargs"], targets, render_mode="rgb_array", render_size=size,
                        poses="test")
    pictures = []
    try:
        obs, _ = env.reset(seed=seed)
        for t in range(frames + 1):
            if t % every == 0:
                # a palette per picture by fast octree: Pillow's default (median cut) took 26 ms a picture,
                # most of a Pepper GIF's time; this one 6 ms, at about 1/255 mean colour error
                pictures.append(Image.fromarray(env.render()).quantize(256, method=Image.Quantize.FASTOCTREE))
            obs, *_ = env.step(act_on(policy, obs))
    finally:
        env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".gif.tmp")
    pictures[0].save(tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=50, loop=0)
    tmp.replace(path)  # atomic: a crash leaves the old GIF or the new one


def tracking_gif(policies, path: Path, sequence: int = 0, moving: int = 1, frames: int = 240, every: int = 3,
                 size: int = 160, seed: int = 1) -> None:
    """An animated GIF of reacher policies following one test sequence (a new pose every ``moving`` frames):
    one row per (title, policy) in ``policies``, each agent beside its mirror, every ``every``-th frame."""
    import cv2
    from PIL import Image

    from mirrorlab.envs import make
    from mirrorlab.ppo import act_on

    rows = []
    for title, policy in policies:
        env = make("reacher", obs_keys=policy.obs_keys, moving=moving, sequences="test", episode_frames=frames,
                   render_mode="rgb_array", render_size=size)
        try:
            obs, _ = env.reset(seed=seed, options={"sequence": sequence, "sequence_start": 0})
            pictures = []
            for t in range(1, frames + 1):
                obs, *_ = env.step(act_on(policy, obs))
                if t % every == 0:
                    img = env.render()
                    cv2.putText(img, title, (8, size - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (20, 20, 20), 1,
                                cv2.LINE_AA)
                    pictures.append(img)
        finally:
            env.close()
        rows.append(pictures)
    gap = np.full((6, rows[0][0].shape[1], 3), 255, np.uint8)
    stacked = [np.concatenate([r[i] if j == 0 else np.concatenate([gap, r[i]]) for j, r in enumerate(rows)])
               for i in range(len(rows[0]))]
    pictures = [Image.fromarray(img).quantize(256, method=Image.Quantize.FASTOCTREE) for img in stacked]
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".gif.tmp")
    pictures[0].save(tmp, format="GIF", save_all=True, append_images=pictures[1:], duration=50, loop=0)
    tmp.replace(path)


def tracking_figure(data: Path, figures: Path) -> None:
    """``reacher-tracking_episode.gif``: the reacher's Table 10 policies on one moving target."""
    from mirrorlab.loaders import load_policy
    from mirrorlab.tracking import TABLE_10_POLICIES

    reacher = [(title, data / ckpt) for agent, title, ckpt, lead in TABLE_10_POLICIES
               if agent == "reacher" and lead is None]
    if all(path.exists() for _, path in reacher):
        tracking_gif([(title.split(" (")[0], load_policy(path)[0]) for title, path in reacher],
                     figures / "reacher-tracking_episode.gif")


def table_10_group(data: Path, rows, at_most: int | None = None) -> list[dict]:
    """Some of Table 10's rows (:func:`mirrorlab.tracking.table_10`), for one job of ``reproduce``."""
    from mirrorlab.tracking import TABLE_10_SEED, table_10

    return table_10(rows, data=data, seed=TABLE_10_SEED, at_most=at_most)


def _run_job(job):
    """(index, fn(*args)) for a job (index, fn, args) of ``reproduce``'s pool."""
    i, fn, args = job
    return i, fn(*args)


def _one_thread() -> None:
    import torch

    torch.set_num_threads(1)


def table_10_lines(results: list[dict]) -> list[str]:
    from mirrorlab.tracking import SKIP_FRAMES, table_10_markdown

    return ["", "## Table 10: moving targets", "",
            "The first test sequences (300 poses of the agent's own random movement, never trained on), a new "
            "target pose every n frames, agents starting from seed 1, exact. Under 0.1 and the mean potential: "
            f"frames after each sequence's first {SKIP_FRAMES}; lag: the shift k minimising the mean distance "
            "between agent(t) and target(t - k); targets reached (n >= 10): under 0.1 within their n frames. "
            "Units: metres (reacher, humanoid), radians (Pepper). The thesis (Table 10) gave no numbers: the "
            "still-target policy \"can not follow the targets at all\" at n = 1 and 3, and \"reached the "
            "targets\" at n = 10.", "", *table_10_markdown(results).rstrip("\n").splitlines(), "",
            "Each row is printed by `python -m mirrorlab evaluate data/CHECKPOINT --moving N --sequences K --seed 1"
            " [--targets understand] [--lead K]` (K: the frames the row leads by), with the checkpoints " + ", ".join(
                f"`data/{c}`" for c in dict.fromkeys(r["checkpoint"] for r in results)) + "."]


def under_data(path: str, data: Path) -> Path:
    """A checkpoint path as a command gave it, relative to the repository root
    (``data/RUN/best.pt``), looked up under ``data``."""
    parts = Path(path).parts
    return data.joinpath(*parts[1:]) if parts and parts[0] == "data" else Path(path)


def runs_behind(ckpt: dict, run: Path, data: Path):
    """Yield (checkpoint, run folder, its path or None) for ``ckpt`` and then each run it went on
    from (``init_policy``), last to first. ``init_policy`` paths are as the command gave them,
    relative to the repository root (``data/RUN/best.pt``) and looked up under ``data``; the walk
    stops at a start that did not ship."""
    import torch

    seen, path = set(), None
    while True:
        yield ckpt, run, path
        start = ckpt.get("ppo", {}).get("init_policy", "")
        if not start:
            return
        path = under_data(start, data)
        if path in seen or not path.exists():  # a start that did not ship: count what is here
            return
        seen.add(path)
        ckpt, run = torch.load(path, weights_only=True, map_location="cpu"), path.parent


def training_chain(ckpt: dict, run: Path, data: Path) -> list[tuple[int, list[dict]]]:
    """The runs behind a checkpoint, first to last: (frames trained, log rows up to them) per run.

    A fine-tune (``init_policy``) starts from another run's checkpoint, which may itself be a
    fine-tune; its frames add to theirs (see :func:`runs_behind`).
    """
    from mirrorlab.runfolder import read_log

    chain = []
    for c, folder, _ in runs_behind(ckpt, run, data):
        rows = read_log(folder / "log.csv") if (folder / "log.csv").exists() else []
        chain.append((int(c["frames"]), [r for r in rows if r["frames"] <= c["frames"]]))
    return chain[::-1]


def chained_rows(chain: list[tuple[int, list[dict]]]) -> list[dict]:
    """The log rows of a training chain, one after the other, frames counted through the chain."""
    out, offset = [], 0
    for frames, rows in chain:
        out += [{**r, "frames": offset + r["frames"]} for r in rows]
        offset += frames
    return out


def chain_frames_to_reach(chain: list[tuple[int, list[dict]]], rate: float = 0.95) -> int | None:
    """Frames, counted through the whole chain, until a periodic pose test first reached ``rate``."""
    offset = 0
    for frames, rows in chain:
        reached = frames_to_reach(rows, rate)
        if reached is not None:
            return offset + reached
        offset += frames
    return None


def frames_to_reach(rows: list[dict], rate: float = 0.95) -> int | None:
    """Frames of training until the periodic pose test first reached ``rate`` of its poses (None: never)."""
    for r in rows:
        if r.get("test_poses_reached", float("nan")) >= rate:
            return int(r["frames"])
    return None


def evaluate_experiment(exp: Experiment, data: Path, figures: Path, poses: int, seed: int,
                        progress: bool = True) -> dict:
    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.plots import potential_plot, training_curve
    from mirrorlab.loaders import load_policy

    run = data / exp.folder
    policy, ckpt = load_policy(run / exp.checkpoint, expect={"env": exp.env, "approach": exp.approach})
    t0 = time.perf_counter()
    understanding = data / f"{exp.env}-understanding" / "best.pt" if exp.targets == "understand" else None
    result = evaluate_poses(policy, exp.env, ckpt["env_kwargs"], poses=poses, seed=seed, targets=exp.targets,
                            understanding=understanding, progress=progress)
    seconds = time.perf_counter() - t0
    chain = training_chain(ckpt, run, data)  # its last run's log is this run's
    if chain[-1][1] and exp.targets == "ground-truth":  # one training curve per run (the understand rows share it)
        runs = f", {len(chain)} chained runs" if len(chain) > 1 else ""
        training_curve(chained_rows(chain), figures / f"{exp.name}_training.png", title=f"{exp.title}: training{runs}")
    potential_plot(result, figures / f"{exp.name}_potential.png", title=f"{exp.title}: potential per pose")
    pose_frames(policy, ckpt, figures / f"{exp.name}_frames.png", seed=seed, targets=exp.targets)
    episode_gif(policy, ckpt, figures / f"{exp.name}_episode.gif", seed=seed, targets=exp.targets)
    return {
        "name": exp.name, "title": exp.title,
        "thesis": {"reached": exp.thesis_reached, "attempted": exp.thesis_attempted,
                   "rate": round(exp.thesis_rate, 4), "percent": exp.thesis_percent,
                   "frames": exp.thesis_frames},
        "mirrorlab": {**result.summary(), "trained_frames": sum(f for f, _ in chain), "own_frames": ckpt["frames"],
                      "eval_seconds": round(seconds, 1), "frames_to_95_percent": chain_frames_to_reach(chain),
                      "runs": len(chain), **teacher_of(ckpt, data),
                      "checkpoint": in_repo(run / exp.checkpoint), "command": ckpt["command"],
                      "git_commit": ckpt["git_commit"]},
    }


def teacher_of(ckpt: dict, data: Path) -> dict:
    """The teacher a checkpoint's run learned from (the ``teacher`` setting, :mod:`mirrorlab.kickstart`), the frames behind it
    (through its own ``init_policy`` chain) and whether the row's frame count already holds them
    (``teacher_in_chain``: the run, or one it went on from, started from the teacher itself, as a
    grafted pixel run does); {} for an untaught run."""
    import torch

    path = ckpt.get("ppo", {}).get("teacher", "")
    if not path:
        return {}
    local = under_data(path, data)
    starts = {p.resolve() for _, _, p in runs_behind(ckpt, Path(), data) if p is not None}
    if not local.exists():
        return {"teacher": path, "teacher_frames": None, "teacher_in_chain": False}
    teacher = torch.load(local, weights_only=True, map_location="cpu")
    return {"teacher": path, "teacher_frames": sum(f for f, _ in training_chain(teacher, local.parent, data)),
            "teacher_in_chain": local.resolve() in starts}


def table_5() -> list[dict]:
    """Table 5: the parameter counts of mirrorlab's networks next to the thesis's."""
    from mirrorlab import envs as mirror_envs
    from mirrorlab.experiments import TABLE_5
    from mirrorlab.networks import APPROACHES, count_parameters, make_network
    from mirrorlab.understanding import UnderstandingNet

    rows = []
    for title, approach, env_name, thesis in TABLE_5:
        if approach == "understanding":
            count = count_parameters(UnderstandingNet(mirror_envs.get_agent(env_name).feature_dim))
        else:
            env = mirror_envs.make(env_name, obs_keys=APPROACHES[approach].obs_keys)
            count = count_parameters(make_network(approach, env.observation_space, env.action_space))
            env.close()
        rows.append({"network": title, "thesis": thesis, "mirrorlab": count})
    return rows


def understanding_errors(data: Path) -> list[dict]:
    """The shipped understanding networks' validation errors, from their checkpoints."""
    from mirrorlab.loaders import load_understanding

    out = []
    for path in sorted(data.glob("*-understanding/best.pt")):
        _, ckpt = load_understanding(path)
        out.append({"env": ckpt["env"], "source": ckpt.get("source", "self"), "epoch": ckpt["epoch"],
                    "val_mse": ckpt["val_mse"],
                    "val_errors": ckpt["val_errors"], "unit": ckpt["unit"], "command": ckpt["command"],
                    "git_commit": ckpt["git_commit"], "checkpoint": in_repo(path)})
    return out


def _reads(understanding: dict) -> str:
    """What an understanding network reads: the agent's own pictures, or the human in its mirror (the dance's)."""
    return "the human in its mirror" if understanding.get("source") == "human" else "its own body"


def evaluate_pepper_run(run, data: Path, figures: Path, poses: int, seed: int, hurray_tries: int = 10,
                        progress: bool = True) -> dict:
    """A Table 6 run: its training cost, the hurray pose held (``hurray_tries`` tries), and random poses reached."""
    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.plots import potential_plot, training_curve
    from mirrorlab.loaders import load_policy
    from mirrorlab.runfolder import read_log

    folder = data / run.name
    policy, ckpt = load_policy(folder / run.checkpoint, expect={"env": "pepper"})
    rows = read_log(folder / "log.csv")
    training_curve(rows, figures / f"{run.name}_training.png", title=f"Pepper {run.title}: training")
    hurray = evaluate_poses(policy, "pepper", ckpt["env_kwargs"], poses=hurray_tries, seed=seed, pose_set="hurray")
    potential_plot(hurray, figures / f"{run.name}_hurray_potential.png",
                   title=f"Pepper {run.title}: potential on the hurray pose (Figure 29)")
    random = evaluate_poses(policy, "pepper", ckpt["env_kwargs"], poses=poses, seed=seed, progress=progress)
    episode_gif(policy, ckpt, figures / f"{run.name}_episode.gif", seed=seed, frames=200, every=2)
    # the CPU time behind the checkpoint: best.pt may have been written long before the run ended
    at_ckpt = next((r for r in rows if r["frames"] == ckpt["frames"]), rows[-1] if rows else {})
    return {"name": run.name, "title": run.title,
            "thesis": {"frames": run.thesis_frames, "hours": run.thesis_hours, "outcome": run.thesis_outcome},
            "mirrorlab": {"trained_frames": ckpt["frames"], "wall_s": ckpt.get("time_s"),
                          "cpu_s": at_ckpt.get("cpu_s"), "hurray": hurray.summary(), "random": random.summary(),
                          "checkpoint": in_repo(folder / run.checkpoint),
                          "command": ckpt["command"], "git_commit": ckpt["git_commit"]}}


def evaluate_reward_run(run: RewardRun, data: Path, figures: Path, poses: int, seed: int,
                        progress: bool = True) -> dict:
    """A Table 7 row: the reacher trained with one reward, by pose evaluation and its training log."""
    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.plots import potential_plot
    from mirrorlab.loaders import load_policy
    from mirrorlab.runfolder import read_log

    folder = data / run.name
    policy, ckpt = load_policy(folder / "best.pt", expect={"env": "reacher", "approach": "modular"})
    trained_with = ckpt["env_kwargs"].get("reward")
    if trained_with != run.reward:
        raise MirrorlabError(f"{folder}/best.pt was trained with the {trained_with!r} reward, not {run.reward!r}: "
                             f"retrain it with `{run.train}`")
    result = evaluate_poses(policy, "reacher", ckpt["env_kwargs"], poses=poses, seed=seed, progress=progress)
    potential_plot(result, figures / f"reward-{run.reward}_potential.png",
                   title=f"Reacher, {run.reward} reward: potential per pose")
    episode_gif(policy, ckpt, figures / f"reward-{run.reward}_episode.gif", seed=seed)
    rows = read_log(folder / "log.csv")
    return {"name": run.name, "reward": run.reward, "thesis": run.thesis_verdict,
            "mirrorlab": {**result.summary(), "trained_frames": ckpt["frames"],
                          "frames_to_95_percent": frames_to_reach(rows),
                          "best_test_poses_reached": max((r["test_poses_reached"] for r in rows
                                                          if r["test_poses_reached"] == r["test_poses_reached"]),
                                                         default=None),
                          "command": ckpt["command"], "git_commit": ckpt["git_commit"]}}


def rewards_markdown(rewards: list[dict]) -> list[str]:
    lines = ["", "## Table 7: the reward functions on the reacher", "",
             "| reward | thesis (Table 7: videos) | mirrorlab: poses reached | median final potential "
             "| mean frames to reach | frames to 95 % (training log) |", "|---|---|---|---|---|---|"]
    for r in rewards:
        m = r["mirrorlab"]
        lines.append(f"| {r['reward']} | {r['thesis']} | {m['reached']}/{m['attempted']} "
                     f"| {m['median_final_potential']} m | {m['mean_frames_to_reach'] or '-'} "
                     f"| {_frames(m['frames_to_95_percent'])} |")
    lines += ["", "Each row: the modular approach, ground-truth targets, the same training command but for "
              "`--reward` (1M frames, seed 0)."]
    return lines


def _frames(n) -> str:
    return f"{n:,}" if n is not None else "never"


def _teacher_frames(n) -> str:
    return f"{n:,} frames" if n is not None else "not shipped"


def _hours(seconds) -> str:
    return "?" if seconds is None or seconds != seconds else f"{seconds / 3600:.2f} h"


def pepper_markdown(pepper: list[dict]) -> list[str]:
    tries = pepper[0]["mirrorlab"]["hurray"]["attempted"] if pepper else 10
    lines = ["", "## Table 6: Pepper", "",
             "| run | thesis frames | thesis time | thesis outcome | mirrorlab frames | mirrorlab wall / CPU time "
             f"| hurray held ({tries} tries) | random poses reached |", "|---|---|---|---|---|---|---|---|"]
    for p in pepper:
        t, m = p["thesis"], p["mirrorlab"]
        h, r = m["hurray"], m["random"]
        lines.append(f"| {p['title']} | {t['frames']:,} | {t['hours']} h | {t['outcome']} | {m['trained_frames']:,} "
                     f"| {_hours(m['wall_s'])} / {_hours(m['cpu_s'])} | {h['reached']}/{h['attempted']} "
                     f"(median final potential {h['median_final_potential']} rad) | {r['reached']}/{r['attempted']} |")
    lines += ["", "The thesis trained on Choregraphe's virtual robot in real time, one robot; mirrorlab trains in "
              "pybullet with 8 environments on 2 CPU cores. Hurray held: the potential (Euclidean distance over "
              "the 12 joint angles) under 0.1 rad for 50 consecutive frames within 300 frames of StandInit."]
    return lines


def results_markdown(results: list[dict], seed: int, counts: list[dict], understanding: list[dict],
                     pepper: list[dict] = (), rewards: list[dict] = ()) -> str:
    lines = [
        "# Results: the thesis vs mirrorlab",
        "",
        f"Pose evaluation by the thesis code's protocol (Euclidean potential under 0.1 for 50 consecutive "
        f"frames, at most 300 frames per pose, agent reset at each target), on poses from the test pool, "
        f"evaluation seed {seed} (never used in training), exact (the policies act in float64: the same counts "
        f"on any x86 CPU and thread count). Written by `make reproduce`.",
        "",
        "## Table 8: poses reached",
        "",
        "| experiment | thesis (Table 8) | thesis frames | mirrorlab | mirrorlab frames | frames to 95 % (training log) |",
        "|---|---|---|---|---|---|",
    ]
    for r in results:
        t, m = r["thesis"], r["mirrorlab"]
        lines.append(f"| {r['title']} | {t['reached']}/{t['attempted']} ({t['percent']:.1f} %) | "
                     f"{t['frames']:,} | {m['reached']}/{m['attempted']} ({100 * m['success_rate']:.1f} %) | "
                     f"{m['trained_frames']:,} | {_frames(m['frames_to_95_percent'])} |")
    lines += ["", "Mirrorlab frames: every frame behind the checkpoint, a fine-tune's (`init_policy`) added to "
              "those of the run it started from. Frames to 95 %: the first periodic test during training (40 or "
              "100 poses of the test pool, seed 10000, ground-truth targets) at which 95 % of its poses were "
              "reached, counted the same way."]
    taught = [r for r in results if r["mirrorlab"].get("teacher")]
    if taught:
        lines += ["", "Taught rows (kickstarted by `teacher`; the frames behind the teacher, which the count above "
                  "leaves out unless the row's chain started from the teacher itself): " + "; ".join(
                      f"{r['title']}: {r['mirrorlab']['teacher']} ({_teacher_frames(r['mirrorlab']['teacher_frames'])}"
                      f"{', counted above: the chain started from it' if r['mirrorlab'].get('teacher_in_chain') else ''})"
                      for r in taught) + "."]
    lines += ["",
              "## Table 5: parameters", "", "| network | thesis | mirrorlab |", "|---|---|---|"]
    for c in counts:
        lines.append(f"| {c['network']} | {c['thesis']:,} | {c['mirrorlab']:,} |")
    if understanding:
        lines += ["", "## Understanding networks: validation error", "",
                  "| env | reads | epoch kept | mean error per key point | per key point |", "|---|---|---|---|---|"]
        for u in understanding:
            scale, unit = (1000, "mm") if u["unit"] == "m" else (1, u["unit"])
            per = ", ".join(f"{k} {scale * v:.1f} {unit}" for k, v in u["val_errors"].items() if k != "mean")
            lines.append(f"| {u['env']} | {_reads(u)} | {u['epoch']} | {scale * u['val_errors']['mean']:.1f} {unit} "
                         f"| {per} |")
    if rewards:
        lines += rewards_markdown(rewards)
    if pepper:
        lines += pepper_markdown(pepper)
    lines += ["", "Checkpoints and the commands that made them:", ""]
    done = {r["name"] for r in results}
    for r in [*results, *[w for w in rewards if w["name"] not in done], *pepper]:
        chosen = r["mirrorlab"].get("checkpoint", "")
        chosen = f" ({Path(chosen).parent.name}/{Path(chosen).name})" if chosen.endswith("last.pt") else ""
        lines.append(f"- {r['name']}{chosen}: `{r['mirrorlab']['command']}` (commit {r['mirrorlab']['git_commit']})")
    for u in understanding:
        lines.append(f"- {u['env']} understanding ({_reads(u)}): `{u['command']}` (commit {u['git_commit']})")
    lines += ["", f"Each row evaluates its run's {CHECKPOINT_NOTE}. A run whose command has `init_policy` goes on "
              "from another run's checkpoint: its frames and times add to that run's (Table 8 counts them in; "
              "Table 6 gives each run's own)."]
    return "\n".join(lines) + "\n"


def reproduce(data: str | Path | None = None, figures: str | Path | None = None, poses: int = 100,
              seed: int = 2026, hurray_tries: int = 10, tracking_sequences: int | None = None,
              tracking_rows=None, workers: int = 2) -> list[dict]:
    """Evaluate the shipped checkpoints and write ``results.md``, ``results.json`` and the figures:
    ``poses`` test poses per row, ``hurray_tries`` per Table 6 run, and Table 10's rows on their
    sequence counts (``tracking_sequences``: at most that many, ``tracking_rows``: only these rows,
    for a quick run), on ``workers`` processes."""
    from mirrorlab.paths import DATA, FIGURES

    if poses < 1 or hurray_tries < 1:
        raise MirrorlabError(f"reproduce needs at least one pose and one hurray try (got --poses {poses}, "
                             f"--hurray-tries {hurray_tries})")
    data, figures = Path(data or DATA), Path(figures or FIGURES)
    shipped = [e for e in TABLE_8 if (data / e.folder / e.checkpoint).exists()
               and (e.targets != "understand" or (data / f"{e.env}-understanding" / "best.pt").exists())]
    if not shipped:
        raise MirrorlabError(f"no shipped checkpoints under {data}/: expected {data}/{TABLE_8[0].folder}/"
                             f"{TABLE_8[0].checkpoint}")
    figures.mkdir(parents=True, exist_ok=True)
    from mirrorlab.tracking import TABLE_10

    # every row is a job of its own, on a pool of `workers` processes of one thread each (make reproduce has
    # two cores). Table 10's rows go first, one job per policy and target source: they are the longest, and
    # the short pose rows after them fill the gaps. A Pool, not an executor: leaving the block on an error
    # or Ctrl-C terminates its workers instead of waiting for them.
    rows_10 = TABLE_10 if tracking_rows is None else tracking_rows
    groups: dict = {}
    for row in rows_10:
        groups.setdefault((row.checkpoint, row.lead, row.targets), []).append(row)
    # Pepper's rows first (its physics is the slowest), then the pictures read by the understanding network
    by_cost = sorted(groups.values(), key=lambda g: ("pepper" not in g[0].title, g[0].targets == "ground-truth"))
    jobs = [("10", f"Table 10: {g[0].title}, {g[0].targets}", table_10_group, (data, g, tracking_sequences))
            for g in by_cost]
    jobs.append(("gif", "Table 10's GIF", tracking_figure, (data, figures)))
    jobs += [("6", f"Pepper {run.title}", evaluate_pepper_run, (run, data, figures, poses, seed, hurray_tries, False))
             for run in TABLE_6 if (data / run.name / run.checkpoint).exists()]
    jobs += [("8", exp.title, evaluate_experiment, (exp, data, figures, poses, seed, False)) for exp in shipped]
    jobs += [("7", f"Reacher, {run.reward} reward", evaluate_reward_run, (run, data, figures, poses, seed, False))
             for run in TABLE_7 if (data / run.name / "best.pt").exists()]
    out: list = [None] * len(jobs)
    t0 = time.perf_counter()
    with multiprocessing.get_context("spawn").Pool(max(1, workers), initializer=_one_thread) as pool:
        for k, (i, result) in enumerate(pool.imap_unordered(_run_job, [(i, fn, args) for i, (_, _, fn, args)
                                                                       in enumerate(jobs)])):
            out[i] = result
            print(f"[{k + 1}/{len(jobs)}, {time.perf_counter() - t0:.0f} s] {jobs[i][1]}", flush=True)
    def of(kind: str) -> list:
        return [r for (k, _, _, _), r in zip(jobs, out) if k == kind]

    results, rewards, pepper = of("8"), of("7"), of("6")
    order = {(row.title, row.targets, row.moving): i for i, row in enumerate(rows_10)}
    moving = sorted((r for group in of("10") for r in group),
                    key=lambda r: order[(r["title"], r["targets"], r["moving"])])
    counts, understanding = table_5(), understanding_errors(data)
    md = results_markdown(results, seed, counts, understanding, pepper, rewards)
    if moving:
        md += "\n".join(table_10_lines(moving)) + "\n"
    report = {"table_8": results, "table_7": rewards, "table_6": pepper, "table_5": counts, "table_10": moving}
    before = figures / "results.json"
    differences = compare_counts(json.loads(before.read_text()), report) if before.exists() else []
    atomic_write_text(figures / "results.md", md)
    atomic_write_text(figures / "results.json", json.dumps({**report, "understanding": understanding}, indent=2) + "\n")
    print()
    print(md)
    print(f"wrote {figures}/results.md, results.json and the figures")
    if before.exists():
        print("every count as in the results this replaced" if not differences else
              "counts that differ from the results this replaced:\n" + "\n".join(f"  {d}" for d in differences))
    return results


def compare_counts(old: dict, new: dict) -> list[str]:
    """The counts (poses reached, hurray held, parameters, Table 10's numbers) of ``new`` results that differ from ``old``'s,
    row by row, one line each ("row: 99/100 before, 98/100 now"); rows in only one of them are named too."""
    def counts(report: dict) -> dict:
        out = {}
        for r in report.get("table_8", []) + report.get("table_7", []):
            out[r["name"]] = f"{r['mirrorlab']['reached']}/{r['mirrorlab']['attempted']}"
        for r in report.get("table_6", []):
            m = r["mirrorlab"]
            out[f"{r['name']} (random poses)"] = f"{m['random']['reached']}/{m['random']['attempted']}"
            out[f"{r['name']} (hurray)"] = f"{m['hurray']['reached']}/{m['hurray']['attempted']}"
        for r in report.get("table_5", []):
            out[f"{r['network']} (parameters)"] = f"{r['mirrorlab']:,}"
        for r in report.get("table_10") or []:
            out[f"Table 10, {r['title']}, {r['targets']}, n = {r['moving']}"] = (
                f"{r['fraction_under_threshold']} under the threshold, mean potential {r['mean_potential']}, "
                f"lag {r['lag_frames']}")
        return out

    a, b = counts(old), counts(new)
    lines = [f"{k}: {a[k]} before, {b[k]} now" for k in a if k in b and a[k] != b[k]]
    lines += [f"{k}: only before ({a[k]})" for k in a if k not in b]
    lines += [f"{k}: new ({b[k]})" for k in b if k not in a]
    return lines


# --- the retrained recipes, on every seed (reproduce --retrain) ------------------------------------------------

def recipe_cpu_s(runs: Path, recipe, seed: int) -> float | None:
    """The CPU seconds of a recipe's own stages at ``seed`` (its dependencies' are theirs), or None
    while a stage is unfinished."""
    from mirrorlab.recipes import stage_folder

    total = 0.0
    for stage in recipe.stages:
        done = stage_folder(runs, recipe.name, seed, stage.name) / "stage.json"
        if not done.exists():
            return None
        total += json.loads(done.read_text())["cpu_s_total"]
    return round(total, 1)


def evaluate_runs(runs: str | Path = "runs", rows=None, recipes=None, seeds: int | None = None, seed: int = 2026,
                  out: str | Path | None = None, progress: bool = True) -> list[dict]:
    """Evaluate every row of ``rows`` (default :data:`mirrorlab.recipes.ROWS`) on each seed its recipe
    was retrained on under ``runs``; write ``results.md`` and ``results.json`` to ``out`` (default:
    ``runs``). A seed whose result is not finished yet is left out of its row, and said so."""
    from statistics import mean

    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.recipes import RECIPES, ROWS, UNDERSTANDING, seeds_of, stage_folder
    from mirrorlab.loaders import load_policy

    rows, recipes, runs = ROWS if rows is None else rows, recipes or RECIPES, Path(runs)
    results = []
    for row in rows:
        recipe = recipes[row.recipe]
        entries, missing = [], []
        for s in seeds_of(recipe, seeds):
            folder = stage_folder(runs, recipe.name, s, recipe.result.name)
            if not (folder / "stage.json").exists():
                missing.append(s)
                continue
            path = folder / recipe.checkpoint
            policy, ckpt = load_policy(path)
            understanding = None
            if row.targets == "understand":
                reader = recipes[UNDERSTANDING[ckpt["env"]]]
                understanding = stage_folder(runs, reader.name, s, reader.result.name) / reader.checkpoint
            if progress:
                print(f"== {row.title}, seed {s}")
            result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.poses, seed=seed,
                                    targets=row.targets, understanding=understanding, progress=progress)
            entry = {"training_seed": s, **result.summary(), "checkpoint": in_repo(path), "trained_frames": ckpt["frames"],
                     "cpu_s": recipe_cpu_s(runs, recipe, s), "git_commit": ckpt["git_commit"]}
            if row.hurray:
                entry["hurray"] = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=row.hurray, seed=seed,
                                                 pose_set="hurray").summary()
            entries.append(entry)
        rates = [e["success_rate"] for e in entries]
        results.append({"table": row.table, "title": row.title, "recipe": row.recipe, "thesis": row.thesis,
                        "targets": row.targets, "poses": row.poses, "seeds": entries, "missing_seeds": missing,
                        "mean": round(mean(rates), 4) if rates else None,
                        "min": min(rates, default=None), "max": max(rates, default=None)})
    out = Path(out or runs)
    out.mkdir(parents=True, exist_ok=True)
    md = seeds_markdown(results, seed)
    atomic_write_text(out / "results.md", md)
    atomic_write_text(out / "results.json", json.dumps({"eval_seed": seed, "rows": results}, indent=2) + "\n")
    if progress:
        print()
        print(md)
        print(f"wrote {out}/results.md and results.json")
    return results


TABLE_TITLES = {"8": "Table 8: poses reached", "7": "Table 7: the reward functions on the reacher",
                "6": "Table 6: Pepper"}


def _percent(rate) -> str:
    return "-" if rate is None else f"{100 * rate:.1f} %"


def seeds_markdown(results: list[dict], seed: int) -> str:
    """The retrained tables: each seed's count, the mean and the min-max over seeds, and each recipe's CPU time."""
    width = max((len(r["seeds"]) + len(r["missing_seeds"]) for r in results), default=1)
    lines = ["# Results: every recipe retrained from scratch", "",
             f"Written by `python -m mirrorlab reproduce --retrain`. Pose evaluation by the thesis code's protocol, "
             f"exact (float64), test poses of evaluation seed {seed}; each training seed's count, then the mean "
             f"and the range over seeds. CPU time: the recipe's own stages on that seed (its dependencies' are "
             f"theirs), in hours."]
    for table, title in TABLE_TITLES.items():
        rows = [r for r in results if r["table"] == table]
        if not rows:
            continue
        hurray = table == "6"
        lines += ["", f"## {title}", "",
                  "| row | recipe | thesis | " + " | ".join(f"seed {i}" for i in range(width))
                  + " | mean | min-max | CPU h (seed 0) |" + (" hurray held |" if hurray else ""),
                  "|" + "---|" * (6 + width + hurray)]
        for r in rows:
            by_seed = {e["training_seed"]: e for e in r["seeds"]}
            cells = [f"{by_seed[i]['reached']}/{by_seed[i]['attempted']}" if i in by_seed
                     else ("not yet" if i in r["missing_seeds"] else "") for i in range(width)]
            span = "-" if r["min"] is None else f"{_percent(r['min'])} - {_percent(r['max'])}"
            cpu = by_seed.get(0, {}).get("cpu_s")
            line = (f"| {r['title']} | `{r['recipe']}` | {r['thesis']} | " + " | ".join(cells)
                    + f" | {_percent(r['mean'])} | {span} | {'-' if cpu is None else f'{cpu / 3600:.2f}'} |")
            if hurray:
                line += " " + ", ".join(f"{e['hurray']['reached']}/{e['hurray']['attempted']}" for e in r["seeds"]) + " |"
            lines.append(line)
    return "\n".join(lines) + "\n"
