"""The command line: ``python -m mirrorlab COMMAND ...`` (or ``mirrorlab COMMAND``).

Commands:
  train      train an approach on an env with PPO (progress bar, CSV log, checkpoints, --resume)
  evaluate   pose evaluation of a checkpoint (JSON with --json, else a short table); --moving N: tracking
  dataset    make the understanding dataset (pictures of the agent's own poses and their states)
  understand train the understanding network on a dataset (progress bar, log.csv, best.pt, --resume)
  poses      write a pose set (poses visited under random movement) to a .npz file, or a sequence pool
  reproduce  evaluate the shipped checkpoints and write the results table and figures
             (--retrain: remake every result from its recipe, locally or on Ray)
  student-copy  write the notebooks with their solutions replaced by `raise NotImplementedError()`
  serve-pepper  serve the simulated Pepper as NAOqi services (ALMotion, ALRobotPosture, ALVideoDevice)
  drive      run a trained Pepper policy on whatever answers NAOqi at a URL (serve-pepper or a robot)
  clip       a motion-capture clip's arms retargeted onto an agent: its demands and the one-frame-behind
             baseline (--out: the target sequence as .npz)
  dance      a trained humanoid or Pepper policy follows a clip: joint, elbow and wrist errors, lag, the
             one-frame-behind baseline (--video: the human, the agent and its target side by side)

A mistake in the input ends with one line on stderr naming the problem and the fix.
"""
from __future__ import annotations

import argparse
import json
import re
import sys

from mirrorlab.core.errors import MirrorlabError, unknown_name
from mirrorlab.cli.validate import SEED, choose, existing, flag, parse_overrides, real, whole, writable

POSES = whole(1, "poses")
FRAMES = whole(1, "frames")


def _add_train(sub):
    p = sub.add_parser("train", help="train with PPO")
    p.add_argument("--env", default="reacher", help="agent: reacher (default), humanoid or pepper")
    p.add_argument("--approach", default="modular", help="network approach: modular (default), semi-modular, "
                   "combined, or tracking (reads the target's velocity too: for moving targets)")
    p.add_argument("--preset", default="tuned", help="PPO preset: tuned (default) or thesis")
    p.add_argument("--frames", type=FRAMES, default=1_000_000, help="total environment frames (all envs together)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--reward", default="velocity", help="absolute, velocity (default), velocity-costs, velocity-hold (mirrorlab's: a bonus for frames within the threshold) or velocity-distance (mirrorlab's, for moving targets: a cost for every frame of distance)")
    p.add_argument("--targets", default="visited", help="visited (default), balanced (visited poses, rare ones drawn more often) or uniform target sampling")
    p.add_argument("--features", default=None,
                   help="what the state and target are made of: the agent's own (default), key_points or "
                        "joint_angles (e.g. a joint-space teacher for the humanoid)")
    p.add_argument("--out", required=True, help="run folder (log.csv, last.pt, best.pt)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a PPO setting, e.g. --set lr=1e-4 (repeatable)")
    p.add_argument("--threads", type=whole(1, "threads"), default=1,
                   help="torch threads (default 1: the networks are small, and two processes each spinning two "
                        "threads on two cores run 20-30x slower)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_evaluate(sub):
    p = sub.add_parser("evaluate", help="pose evaluation of a checkpoint")
    p.add_argument("checkpoint")
    p.add_argument("--poses", type=POSES, default=100, help="number of target poses (100)")
    p.add_argument("--seed", type=SEED, default=1, help="evaluation seed (targets and start poses)")
    p.add_argument("--threshold", type=real(above=0), default=0.1, help="potential under which a frame counts (0.1)")
    p.add_argument("--hold", type=FRAMES, default=50, help="consecutive frames under the threshold to reach a pose (50)")
    p.add_argument("--max-frames", type=FRAMES, default=300, help="frames per pose before moving on (300)")
    p.add_argument("--potential", default="euclidean", help="euclidean (thesis code, default) or sum-abs (thesis text)")
    p.add_argument("--pose-set", default="test", help="test (default), train, a .npz pose file, or a named pose of the agent (pepper: hurray)")
    p.add_argument("--targets", default="ground-truth",
                   help="ground-truth (default) or understand: the target state is the understanding network's guess")
    p.add_argument("--understanding", default=None,
                   help="understanding checkpoint for --targets understand (default: data/ENV-understanding/best.pt)")
    p.add_argument("--stochastic", action="store_true", help="sample actions instead of taking the mean")
    p.add_argument("--trace", help="write the potential of every frame to this CSV")
    p.add_argument("--plot", help="write a potential plot (PNG) like the thesis's Figure 25")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--moving", type=whole(1, "frames per target pose"), default=None, metavar="N",
                   help="moving targets instead of the pose protocol: follow sequences of connected poses, a new "
                        "pose every N frames (1: every frame), and report the tracking metrics")
    p.add_argument("--sequences", type=whole(1, "sequences"), default=None, metavar="K",
                   help="with --moving: the first K sequences of the sequence set (100)")
    p.add_argument("--sequence-set", default=None,
                   help="with --moving: test (default, never trained on), train, or a .npz sequence file")
    p.add_argument("--lead", type=real(least=0), default=None, metavar="K",
                   help="with --moving: a tracking policy acts on its target led K frames along the target's "
                        "velocity (g + K v; mirrorlab.evaluation.lead)")


def _add_poses(sub):
    p = sub.add_parser("poses", help="write a pose set made by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--n", type=POSES, default=1000, help="number of poses")
    p.add_argument("--seed", type=SEED, default=1)
    p.add_argument("--hold", type=FRAMES, default=10, help="frames each random action is held")
    p.add_argument("--pool", choices=("train", "test"),
                   help="write the named pool instead (its own size, seed and hold; --out defaults to "
                        "data/poses/<env>-<pool>.npz, the file training and evaluation read)")
    p.add_argument("--sequences", choices=("train", "test"),
                   help="write the named sequence pool instead (moving targets: 100 sequences of 300 connected "
                        "poses; --out defaults to data/sequences/<env>-<pool>.npz)")
    p.add_argument("--out", help=".npz file (required without --pool or --sequences)")


def _add_dataset(sub):
    p = sub.add_parser("dataset", help="make the understanding dataset by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--train", type=whole(1, "pictures"), default=200_000, help="training pictures (200000)")
    p.add_argument("--val", type=whole(1, "pictures"), default=100_000, help="validation pictures (100000)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--image-size", type=whole(8, "pixels"), default=40, help="picture side in pixels (40)")
    p.add_argument("--workers", type=whole(1, "processes"), default=None, help="parallel processes (default: one per core)")
    p.add_argument("--source", default="self",
                   help="whose pictures: self (default, the agent's own body) or human (the human in the mirror "
                        "mimicking the agent's poses; humanoid and pepper)")
    p.add_argument("--out", required=True, help="dataset folder")


def _add_understand(sub):
    p = sub.add_parser("understand", help="train the understanding network")
    p.add_argument("--dataset", required=True, help="dataset folder made by `dataset`")
    p.add_argument("--epochs", type=whole(1, "epochs"), default=20)
    p.add_argument("--batch", type=whole(1, "pictures"), default=1024, help="minibatch size (1024, the thesis)")
    p.add_argument("--lr", type=real(above=0), default=3e-4, help="Adam learning rate (3e-4, the thesis)")
    p.add_argument("--anneal", action="store_true",
                   help="take the learning rate linearly from --lr to 0 over the run (the recipes do)")
    p.add_argument("--seed", type=SEED, default=0)
    p.add_argument("--out", required=True, help="run folder (log.csv, last.pt, best.pt)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument("--network", default="understanding",
                   help="understanding (default: picture -> pose), pixels (the pixel approaches' embedding, "
                        "pretrained to read both poses of an (image, target image) pair; use it with "
                        "train --set init_pixels=OUT/best.pt) or target-pixels (the same embedding reading "
                        "the target pose alone: a combined run grafts a modular policy onto it)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_reproduce(sub):
    p = sub.add_parser("reproduce", help="evaluate shipped checkpoints, write results and figures")
    p.add_argument("--data", default=None, help="folder of shipped runs (default: the checkout's data/)")
    p.add_argument("--figures", default=None, help="folder for the results table and figures (default: figures/)")
    p.add_argument("--poses", type=POSES, default=None,
                   help="test poses per row instead of each row's own (1,000 for a headline row, else 100)")
    p.add_argument("--seed", type=SEED, default=2026, help="evaluation seed (not used in training)")
    p.add_argument("--hurray-tries", type=whole(1, "tries"), default=None,
                   help="tries at Pepper's hurray pose per Table 6 row instead of its own (10)")
    p.add_argument("--retrain", action="store_true",
                   help="retrain the recipes from scratch under --runs (finished stages are skipped, a partly "
                        "trained one resumes), then evaluate them on every seed")
    p.add_argument("--only", nargs="+", metavar="NAME", default=None,
                   help="with --retrain: only these recipes (--plan lists them)")
    p.add_argument("--seeds", type=whole(1, "seeds"), default=None,
                   help="with --retrain: the first N training seeds of each recipe (default: each recipe's own, "
                        "3 for the headline rows)")
    p.add_argument("--jobs", type=whole(1, "jobs"), default=1, help="with --retrain: stages run at once, one core each (1)")
    p.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                   help="with --retrain: run each stage as a Ray task, on a local Ray instance or on the cluster "
                        "at ADDRESS (auto, ray://HOST:10001); the runs folder must be shared by every node")
    p.add_argument("--runs", default="runs", help="with --retrain: the folder of the retrained runs (runs/)")
    p.add_argument("--no-progress", action="store_true", help="with --retrain: no progress bars")
    p.add_argument("--plan", action="store_true",
                   help="with --retrain: list the recipes and the plan's stages, finished or not, and stop")
    p.add_argument("--ship", action="store_true",
                   help="with --retrain: then copy seed 0's results (the checkpoints the tables evaluate, their "
                        "logs and provenance) into --data (data/), which `make reproduce` evaluates")


def _add_student_copy(sub):
    p = sub.add_parser("student-copy", help="write the student copy of the notebooks (solutions taken out)")
    p.add_argument("out", metavar="OUT_DIR", help="folder for the student notebooks (e.g. student/)")
    p.add_argument("--notebooks", default=None, help="folder of the course notebooks (default: the checkout's notebooks/)")


def _add_serve_pepper(sub):
    p = sub.add_parser("serve-pepper", help="serve the simulated Pepper as NAOqi services")
    p.add_argument("--listen", default="tcp://127.0.0.1:9559",
                   help="URL to listen at (default tcp://127.0.0.1:9559, loopback; port 0 picks a free one)")
    p.add_argument("--gui", action="store_true", help="show the robot in pybullet's window")
    p.add_argument("--lockstep", action="store_true",
                   help="time moves only when a client waits (MirrorlabSimulation.sleepUntil, blocking motions): "
                        "deterministic evaluations, as fast as the CPU allows")


def _add_drive(sub):
    p = sub.add_parser("drive", help="run a trained Pepper policy on a NAOqi robot or serve-pepper")
    p.add_argument("checkpoint", nargs="?", help="a Pepper policy's best.pt (not needed with --rest)")
    p.add_argument("--url", default="tcp://127.0.0.1:9559",
                   help="the robot's NAOqi URL: tcp://IP:9559 (NAOqi 2.5), tcps://IP:9503 (2.9, with --user)")
    what = p.add_mutually_exclusive_group()
    what.add_argument("--pose", default="hurray", help="target pose: hurray (default)")
    what.add_argument("--clip", help="a dance clip to follow, retargeted onto Pepper (dance_a, ...; see the clip command)")
    p.add_argument("--speed", type=real(above=0), default=0.5, help="with --clip: the clip's speed (0.5: half speed)")
    p.add_argument("--frames", type=whole(1, "frames"), default=300, help="frames of 0.05 s (300)")
    p.add_argument("--camera", help="picture of the robot for pixel policies: a device index, a stream URL or a video file")
    p.add_argument("--crop", type=whole(0, "pixels"), nargs=4, metavar=("X", "Y", "W", "H"), help="the robot's box in the camera picture")
    p.add_argument("--timeout", type=real(above=0), default=5.0, help="seconds before a silent robot counts as hung (5)")
    p.add_argument("--user", help="NAOqi 2.9 login (nao); the password comes from $NAOQI_PASSWORD")
    p.add_argument("--rest", action="store_true", help="only rest the robot at --url now (emergency rest)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def _add_clip(sub):
    p = sub.add_parser("clip", help="retarget a motion-capture clip onto an agent; its baselines")
    p.add_argument("clip", help="a clip's name (dance_a, dance_b, walk, ...) or a DeepMimic clip file")
    p.add_argument("--env", default="humanoid", help="agent: humanoid (default) or pepper")
    p.add_argument("--speed", type=real(above=0), default=1.0,
                   help="speed factor (1: the clip's own; 0.5: half speed, twice as long)")
    p.add_argument("--hz", type=real(above=0), default=None,
                   help="frames per second of the sequence (default: the agent's own, 60.6 humanoid, 20 Pepper)")
    p.add_argument("--out", help="write the target sequence to this .npz (q, raw, driven, key_points, body, times)")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def _add_dance(sub):
    p = sub.add_parser("dance", help="a trained policy follows a motion-capture clip retargeted onto its agent")
    p.add_argument("checkpoint", help="a humanoid or Pepper policy (best.pt or last.pt)")
    p.add_argument("--clip", default="dance_a", help="a clip's name (dance_a, dance_b, walk, ...; see the clip "
                                                     "command), or all: every clip in the folder, one row each")
    p.add_argument("--speed", type=real(above=0), default=1.0, help="speed factor (1: the clip's own; 0.5: half speed)")
    p.add_argument("--cycles", type=whole(1, "cycles"), default=2, help="times the clip is played (2)")
    p.add_argument("--targets", default="ground-truth",
                   help="ground-truth (default): the retargeted joint angles; understand: read from pictures")
    p.add_argument("--understanding", help="with --targets understand: the understanding network to read with")
    p.add_argument("--seed", type=SEED, default=1, help="the agent's start pose")
    p.add_argument("--lead", type=real(least=0), default=None, metavar="K",
                   help="a tracking policy acts on its target led K frames along the target's velocity")
    p.add_argument("--video", help="write the human, the agent and its target side by side: OUT.mp4 or OUT.gif")
    p.add_argument("--json", action="store_true", help="print a JSON object")


def cmd_dance(a) -> int:
    from mirrorlab.dance import perform as dance
    from mirrorlab.human.arms import GEOMETRY
    from mirrorlab.human.clips import clip_names, load_clip
    from mirrorlab.core.checkpoint import load_checkpoint
    from mirrorlab.evaluation.still import TARGET_SOURCES
    from mirrorlab.learning.loaders import load_policy

    clips = clip_names() if a.clip == "all" else [a.clip]
    with flag("--clip"):
        load_clip(clips[0])
    choose("--targets", a.targets, TARGET_SOURCES, "target source")
    if a.video and len(clips) > 1:
        raise MirrorlabError("--video writes one clip: give --clip NAME with it, not --clip all")
    if a.video:
        writable("--video", a.video, suffixes=(".mp4", ".gif"))
    ckpt = load_checkpoint(a.checkpoint)
    if ckpt["env"] not in GEOMETRY:
        raise MirrorlabError(f"checkpoint {a.checkpoint} is a {ckpt['env']} policy: a clip's arms go onto humanoid or "
                             f"pepper; give one of their policies")
    if a.understanding and a.targets != "understand":
        raise MirrorlabError("--understanding: read only with --targets understand: add that, or leave it out")
    if a.targets == "understand":
        with flag("--understanding"):
            dance.human_understanding(ckpt["env"], a.understanding)
    _check_lead(a, ckpt)
    policy, ckpt = load_policy(a.checkpoint)
    if len(clips) > 1:
        return _dance_every_clip(a, policy, ckpt, clips)
    summary = dance.follow(policy, ckpt, a.clip, speed=a.speed, cycles=a.cycles, seed=a.seed, targets=a.targets,
                           understanding=a.understanding, video=a.video, lead=a.lead)
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            if isinstance(value, dict):
                value = ", ".join(f"{k} {v}" for k, v in value.items())
            print(f"{key:<20}  {value}")
    return 0


def _dance_every_clip(a, policy, ckpt: dict, clips: list[str]) -> int:
    """``dance --clip all``: every clip's measures, a row each (a Markdown table, or a JSON list). A clip that
    does not loop (getup_*, backflip, ...) is played once."""
    from tqdm import tqdm

    from mirrorlab.dance import perform as dance


    from mirrorlab.human.clips import load_clip
    rows = [dance.follow(policy, ckpt, clip, speed=a.speed, seed=a.seed, targets=a.targets,
                         cycles=a.cycles if load_clip(clip).loop == "wrap" else 1,
                         understanding=a.understanding, lead=a.lead)
            for clip in tqdm(clips, desc="clips", unit="clip", disable=a.json)]
    if a.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("| clip | cycles | frames | joint rad | elbow mm | wrist mm | wrist vs human mm | lag | within the threshold "
          "| one frame behind: wrist mm |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['clip']} | {r['cycles']} | {r['frames']} | {r['joint_error_rad']:.3f} | {r['elbow_error_mm']:.1f} | "
              f"{r['wrist_error_mm']:.1f} | {r['wrist_vs_human_mm']:.1f} | {r['lag_frames']} | "
              f"{100 * r['within_threshold']:.1f} % | {r['one_frame_behind']['wrist_error_mm']:.1f} |")
    return 0


def cmd_clip(a) -> int:
    from mirrorlab.dance import perform as dance
    from mirrorlab.human import motion
    from mirrorlab.human.arms import GEOMETRY
    from mirrorlab.human.clips import load_clip, resample
    from mirrorlab.envs import get_agent

    with flag("clip"):
        clip = load_clip(a.clip)
    with flag("--env"):
        agent = get_agent(a.env)
        if agent.name not in GEOMETRY:
            raise MirrorlabError(f"{a.env} has no arms to take a clip's: use humanoid or pepper")
    if a.out:
        writable("--out", a.out, suffixes=(".npz",))
    dt = 1.0 / a.hz if a.hz else agent.physics.timestep * agent.physics.frame_skip
    r = motion.retarget(resample(clip, speed=a.speed, dt=dt), agent)
    body = dance.body_key_points(agent.name, r.q)
    summary = {"clip": clip.name, "env": agent.name, "speed": a.speed, "frame_s": round(dt, 6), "frames": len(r.q),
               "seconds": round(float(r.times[-1]), 4), "clip_seconds": round(clip.duration, 4),
               "frames_outside_limits": round(float(r.clamped[:, r.driven].any(1).mean()), 4),
               "retarget_loss": dance.retarget_loss(r, body),
               "one_frame_behind": dance.behind_baseline(r, 1, body),
               "human_one_frame_behind_at_clip_scale": dance.human_behind_baseline(clip),
               "joints": dance.demands(r, agent.joints)}
    if a.out:
        motion.save_sequence(a.out, r, body=body, meta=summary)
        summary["out"] = a.out
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        for k, v in summary.items():
            if k != "joints":
                print(f"{k:<38}  {v}")
        for j, v in summary["joints"].items():
            print(f"  {j:<22} outside limits {v['outside_limits']:.3f}, step p95 {v['step_p95_rad']:.3f} rad, "
                  f"max {v['step_max_rad']:.3f} rad")
    return 0


def cmd_train(a) -> int:
    import torch

    from mirrorlab.training.loop import train
    from mirrorlab.training.spec import BadChoice, RunSpec

    try:
        spec = RunSpec.build(env=a.env, approach=a.approach, preset=a.preset, frames=a.frames, seed=a.seed,
                             out=writable("--out", a.out, "folder"), resume=a.resume, reward=a.reward,
                             targets=a.targets, overrides=parse_overrides(a.set), features=a.features)
    except BadChoice as e:
        raise MirrorlabError(f"--{e.field}: {e}") from None
    torch.set_num_threads(a.threads)
    out = train(spec, progress=not a.no_progress)
    print(f"done: {out}/best.pt (best test), {out}/last.pt, {out}/log.csv")
    return 0


def _check_evaluate(a) -> None:
    """The evaluate flags, checked on the checkpoint's metadata before its policy (and any env) is made."""
    from mirrorlab.core.checkpoint import load_checkpoint
    from mirrorlab.envs import get_agent
    from mirrorlab.evaluation.still import POTENTIALS, TARGET_SOURCES, understanding_checkpoint
    from mirrorlab.envs.poses import POOL_SEEDS, PoseSet

    if a.hold > a.max_frames:
        raise MirrorlabError(f"--hold: {a.hold} frames can never fit in --max-frames {a.max_frames}: "
                             f"give --hold at most --max-frames")
    choose("--potential", a.potential, POTENTIALS)
    choose("--targets", a.targets, TARGET_SOURCES, "target source")
    if a.understanding is not None and a.targets != "understand":
        raise MirrorlabError("--understanding: read only with --targets understand: add that, or leave it out")
    if a.trace:
        writable("--trace", a.trace)
    if a.plot:
        from matplotlib.figure import Figure

        writable("--plot", a.plot, suffixes=tuple(f".{s}" for s in Figure().canvas.get_supported_filetypes()),
                 fix="give an image file name, e.g. potential.png (.pdf, .svg: any type matplotlib writes)")
    ckpt = load_checkpoint(a.checkpoint)
    agent = get_agent(ckpt["env"])
    _check_moving(a, agent)
    _check_lead(a, ckpt)
    if a.pose_set.endswith(".npz"):
        with flag("--pose-set"):
            PoseSet.load(a.pose_set, agent)
    else:  # FILE.npz only names the choice: a path ending in .npz is read above
        choose("--pose-set", a.pose_set, (*POOL_SEEDS, *agent.named_poses, "FILE.npz"), "pose set")
    if a.targets == "understand":
        from mirrorlab.learning.loaders import load_understanding

        with flag("--targets"):
            path = understanding_checkpoint(ckpt["env"], a.understanding)
        with flag("--understanding"):
            load_understanding(path, env=ckpt["env"], image_size=ckpt["env_kwargs"].get("image_size", 40))


def _check_lead(a, ckpt: dict) -> None:
    """--lead needs a policy that reads the target's velocity: checked on the checkpoint, before any env."""
    from mirrorlab.learning.networks import TRACKING_APPROACHES

    if a.lead is not None and ckpt.get("approach") not in TRACKING_APPROACHES:
        raise MirrorlabError(f"--lead needs a tracking policy, one that reads target_velocity; {a.checkpoint} is "
                             f"{ckpt.get('approach')}: give a policy trained with --approach tracking, or leave --lead out")


def _check_moving(a, agent) -> None:
    """--moving's flags: the pose protocol's flags refused with it, its own refused without it."""
    from mirrorlab.envs.sequences import SEQUENCE_SEEDS, SequenceSet, sequence_pool

    if a.moving is None:
        for name, value in (("--sequences", a.sequences), ("--sequence-set", a.sequence_set), ("--lead", a.lead)):
            if value is not None:
                raise MirrorlabError(f"{name}: read only with --moving N: add --moving, or leave {name} out")
        return
    static = {"--poses": a.poses != 100, "--hold": a.hold != 50, "--max-frames": a.max_frames != 300,
              "--pose-set": a.pose_set != "test"}
    for name, given in static.items():
        if given:
            raise MirrorlabError(f"{name}: the pose protocol's, not read with --moving (each sequence runs to its "
                                 f"end): leave {name} out, or use --sequences K")
    a.sequence_set = a.sequence_set or "test"
    if not a.sequence_set.endswith(".npz"):  # FILE.npz only names the choice: a path ending in .npz is read below
        choose("--sequence-set", a.sequence_set, (*SEQUENCE_SEEDS, "FILE.npz"), "sequence set")
    with flag("--sequence-set"):
        pool = SequenceSet.load(a.sequence_set, agent) if a.sequence_set.endswith(".npz") else sequence_pool(
            agent, a.sequence_set)
    a.sequences = a.sequences or min(100, len(pool))
    if a.sequences > len(pool):
        raise MirrorlabError(f"--sequences: {a.sequences} sequences, but {a.sequence_set} holds {len(pool)}: "
                             f"give at most {len(pool)}")


def _evaluate_moving(a, policy, ckpt) -> dict:
    """``evaluate --moving N``: the tracking metrics (and --trace, --plot) of ``policy``."""
    from mirrorlab.evaluation.tracking import evaluate_moving

    if a.lead is not None:
        from mirrorlab.evaluation.lead import Lead

        policy = Lead(policy, a.lead)
    result = evaluate_moving(policy, ckpt["env"], ckpt["env_kwargs"], moving=a.moving, sequences=a.sequences,
                             sequence_set=a.sequence_set, seed=a.seed, threshold=a.threshold, potential=a.potential,
                             targets=a.targets, deterministic=not a.stochastic, understanding=a.understanding,
                             progress=not a.json)
    if a.trace:
        result.save_trace(a.trace)
    if a.plot:
        from mirrorlab.results.plots import tracking_plot

        from mirrorlab.training.kickstart import env_features

        unit = "rad" if env_features(ckpt["env"], ckpt["env_kwargs"]) == "joint_angles" else "m"
        tracking_plot(result, a.plot, title=f"{ckpt['env']} {ckpt['approach']}: a new target every {a.moving} "
                                            f"frames", unit=unit)
    return {**result.summary(), **({"lead_frames": a.lead} if a.lead is not None else {})}


def cmd_evaluate(a) -> int:
    from mirrorlab.evaluation.still import evaluate_poses
    from mirrorlab.learning.loaders import load_policy

    _check_evaluate(a)
    policy, ckpt = load_policy(a.checkpoint)
    if a.moving is not None:
        summary = {"checkpoint": a.checkpoint, "env": ckpt["env"], "approach": ckpt["approach"],
                   "trained_frames": ckpt["frames"], **_evaluate_moving(a, policy, ckpt)}
        _print_summary(summary, a.json)
        return 0
    result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=a.poses, seed=a.seed,
                            threshold=a.threshold, hold=a.hold, max_frames=a.max_frames, potential=a.potential,
                            pose_set=a.pose_set, targets=a.targets, deterministic=not a.stochastic,
                            progress=not a.json, understanding=a.understanding)
    summary = {"checkpoint": a.checkpoint, "env": ckpt["env"], "approach": ckpt["approach"],
               "trained_frames": ckpt["frames"], **result.summary()}
    if a.trace:
        result.save_trace(a.trace)
    if a.plot:
        from mirrorlab.results.plots import potential_plot

        potential_plot(result, a.plot, title=f"{ckpt['env']} {ckpt['approach']}: potential per pose")
    _print_summary(summary, a.json)
    return 0


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2))
    else:
        width = max(len(k) for k in summary)
        for k, v in summary.items():
            print(f"{k:<{width}}  {v}")


def cmd_poses(a) -> int:
    from mirrorlab.envs import get_agent
    from mirrorlab.envs.poses import make_named_pool, pool_path, random_movement

    with flag("--env"):
        agent = get_agent(a.env)
    if a.out:
        writable("--out", a.out, suffixes=(".npz",))  # what --pose-set reads
    if a.sequences:
        from mirrorlab.envs.sequences import make_named_sequences, sequence_path

        if a.pool:
            raise MirrorlabError("--sequences: writes a sequence pool, --pool a pose pool: give one of them")
        pool, out = make_named_sequences(agent, a.sequences), a.out or sequence_path(a.env, a.sequences)
        pool.save(out)
        print(f"wrote {len(pool)} {a.env} sequences of {pool.frames} poses to {out}")
        return 0
    if a.pool:
        poses, a.out = make_named_pool(agent, a.pool), a.out or pool_path(a.env, a.pool)
    elif not a.out:
        raise MirrorlabError("poses needs --out FILE.npz (or --pool train|test for a named pool)")
    else:
        poses = random_movement(agent, a.n, a.seed, hold=a.hold)
    poses.save(a.out)
    print(f"wrote {len(poses)} {a.env} poses to {a.out}")
    return 0


def cmd_dataset(a) -> int:
    from mirrorlab.training.dataset import make_dataset
    from mirrorlab.envs import get_agent

    from mirrorlab.training.dataset import SOURCES

    with flag("--env"):
        get_agent(a.env)
    choose("--source", a.source, SOURCES, "picture source")
    if a.source == "human":
        from mirrorlab.human.arms import GEOMETRY

        if get_agent(a.env).name not in GEOMETRY:
            raise MirrorlabError(f"--source human: {a.env} has no arms for a human to mimic: use --env humanoid "
                                 f"or pepper")
    writable("--out", a.out, "folder")
    out = make_dataset(a.env, a.out, train=a.train, val=a.val, seed=a.seed, image_size=a.image_size,
                       workers=a.workers, source=a.source)
    whose = f"the human mimicking {a.env}" if a.source == "human" else a.env
    print(f"wrote {a.train} training and {a.val} validation pictures of {whose} to {out}")
    return 0


def cmd_understand(a) -> int:
    from mirrorlab.training.dataset import read_meta
    from mirrorlab.learning.understanding import KINDS
    from mirrorlab.training.understanding_training import train_understanding

    choose("--network", a.network, KINDS)
    with flag("--dataset"):
        read_meta(a.dataset)
    writable("--out", a.out, "folder")
    out = train_understanding(a.dataset, a.out, epochs=a.epochs, batch=a.batch, lr=a.lr, seed=a.seed,
                              resume=a.resume, progress=not a.no_progress, network=a.network,
                              anneal=a.anneal)
    print(f"done: {out}/best.pt (lowest validation error), {out}/last.pt, {out}/log.csv")
    return 0


def cmd_reproduce(a) -> int:
    from mirrorlab.core.errors import MirrorlabError

    if not a.retrain:
        given = [f for f, v in (("--only", a.only), ("--seeds", a.seeds), ("--ray", a.ray)) if v is not None]
        given += [f for f, v in (("--jobs", a.jobs != 1), ("--runs", a.runs != "runs"), ("--plan", a.plan),
                                 ("--no-progress", a.no_progress), ("--ship", a.ship)) if v]
        if given:
            raise MirrorlabError(f"{given[0]} is for retraining: add --retrain")
        from mirrorlab.results.reproduce import reproduce

        if a.data:
            existing("--data", a.data, "folder", "give the folder of shipped runs (default: the checkout's data/)")
        if a.figures:
            writable("--figures", a.figures, "folder")
        reproduce(data=a.data, figures=a.figures, poses=a.poses, seed=a.seed, hurray_tries=a.hurray_tries)
        return 0
    from mirrorlab.results.recipes import RECIPES, plan
    from mirrorlab.results.retrain import check_ray_address, describe, retrain

    for name in a.only or []:
        if name not in RECIPES:
            raise MirrorlabError(f"--only: {unknown_name('recipe', name, RECIPES)}")
    writable("--runs", a.runs, "folder")
    if a.ray:
        check_ray_address(a.ray)
    tasks = plan(only=a.only, seeds=a.seeds, runs=a.runs)
    if a.plan:
        print(describe(tasks))
        return 0
    retrain(tasks, jobs=a.jobs, ray=a.ray, progress=not a.no_progress)
    from mirrorlab.results.recipes import ROWS
    from mirrorlab.results.reproduce import evaluate_runs

    chosen = [r for r in ROWS if a.only is None or r.recipe in a.only]
    if chosen:
        print(f"all {len(tasks)} stages finished under {a.runs}/; evaluating")
        evaluate_runs(a.runs, rows=chosen, seeds=a.seeds, seed=a.seed, out=a.figures or a.runs,
                      progress=not a.no_progress)
    else:
        print(f"all {len(tasks)} stages finished under {a.runs}/; no row of the pose tables reads "
              f"{', '.join(a.only)}: nothing to evaluate")
    if a.ship:
        from mirrorlab.core.paths import DATA
        from mirrorlab.results.retrain import ship

        shipped = ship(a.runs, a.data or DATA, {n: r for n, r in RECIPES.items() if a.only is None or n in a.only})
        print(f"shipped seed 0 of {len(shipped)} recipes into {a.data or DATA}/: {', '.join(p.name for p in shipped)}")
    return 0


def cmd_student_copy(a) -> int:
    from mirrorlab.core.paths import REPO
    from mirrorlab.course.student import make_student_copy

    if a.notebooks:
        existing("--notebooks", a.notebooks, "folder", "give the folder of the course's .ipynb notebooks")
    written = make_student_copy(a.notebooks or REPO / "notebooks", a.out)
    print(f"wrote {len(written)} student notebooks to {a.out} ({sum(n for _, n in written)} solutions taken out)")
    return 0


def cmd_serve_pepper(a) -> int:
    from mirrorlab.naoqi.server import serve
    from mirrorlab.cli.validate import naoqi_url

    naoqi_url("--listen", a.listen)

    serve(a.listen, gui=a.gui, lockstep=a.lockstep, announce=lambda line: print(line, flush=True))
    # the session is closed and nothing is left to write: leave without the interpreter's teardown, in which
    # qi's C++ runtime, its threads still winding down, now and then aborts (measured: 1 exit in 4 under load)
    import os

    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def cmd_drive(a) -> int:
    import os

    from mirrorlab.core.errors import MirrorlabError
    from mirrorlab.naoqi.drive import drive, emergency_rest

    from mirrorlab.cli.validate import naoqi_url

    naoqi_url("--url", a.url)
    if a.user is not None and not a.user.strip():
        raise MirrorlabError("--user: an empty login: give the robot's login (nao on NAOqi 2.9), or leave it out")
    if a.clip:
        from mirrorlab.human.clips import load_clip

        with flag("--clip"):
            load_clip(a.clip)
    if a.camera and not a.camera.isdigit() and "://" not in a.camera:
        existing("--camera", a.camera, "file", "give a device index (0), a stream URL or an existing video file")
    if a.checkpoint and not a.rest:
        from mirrorlab.core.checkpoint import load_checkpoint
        from mirrorlab.envs import get_agent

        existing("checkpoint", a.checkpoint, "file", "give a Pepper policy's best.pt")
        with flag("checkpoint"):
            ckpt = load_checkpoint(a.checkpoint)
        if ckpt.get("env") != "pepper" or ckpt.get("kind", "policy") != "policy":
            raise MirrorlabError(f"checkpoint: {a.checkpoint} is not a Pepper policy ({ckpt.get('env')}): give a "
                                 f"Pepper run's best.pt, e.g. data/pepper-random/best.pt")
        choose("--pose", a.pose, get_agent("pepper").named_poses, "pose")
    password = os.environ.get("NAOQI_PASSWORD") if a.user else None
    if a.rest:
        emergency_rest(a.url, timeout=a.timeout, user=a.user, password=password)
        print(f"rested the robot at {a.url}")
        return 0
    if not a.checkpoint:
        raise MirrorlabError("drive needs a checkpoint (a Pepper policy's best.pt), or --rest")
    summary = drive(a.checkpoint, a.url, pose=a.pose, clip=a.clip, speed=a.speed, frames=a.frames, camera=a.camera,
                    crop=a.crop,
                    timeout=a.timeout, user=a.user, password=password,
                    report=(lambda line: None) if a.json else (lambda line: print(line, flush=True)))
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print(", ".join(f"{k} {v}" for k, v in summary.items()))
    return 0


COMMANDS = {"train": (_add_train, cmd_train), "evaluate": (_add_evaluate, cmd_evaluate),
            "dataset": (_add_dataset, cmd_dataset), "understand": (_add_understand, cmd_understand),
            "poses": (_add_poses, cmd_poses), "reproduce": (_add_reproduce, cmd_reproduce),
            "student-copy": (_add_student_copy, cmd_student_copy),
            "serve-pepper": (_add_serve_pepper, cmd_serve_pepper), "drive": (_add_drive, cmd_drive),
            "clip": (_add_clip, cmd_clip), "dance": (_add_dance, cmd_dance)}
"""command name -> (the function adding its flags, the function running it)"""


class Parser(argparse.ArgumentParser):
    """argparse whose own errors (a missing value, an unknown choice...) are one-line
    :class:`MirrorlabError`s naming the flag and the fix, without the usage dump."""

    def error(self, message: str):
        raise MirrorlabError(_one_line(message, self.prog))


def _one_line(message: str, prog: str) -> str:
    """argparse's error ``message`` as ``--flag: what is wrong: the fix``."""
    see = f"see `{prog} --help`"
    if m := re.fullmatch(r"argument (\S+): (.*)", message):
        name, problem = m[1].split("/")[-1], m[2]
        if c := re.fullmatch(r"invalid choice: '(.*)' \(choose from (.*)\)", problem):
            choices = [s.strip("'") for s in c[2].split(", ")]
            error = str(unknown_name(name.lstrip("-"), c[1], choices))
            return f"{name}: {error}" if name.startswith("-") else error  # the command itself has no flag
        if problem.startswith("expected"):
            return f"{name}: no value given: put one after {name} ({see})"
        if problem.startswith("ignored explicit argument"):
            return f"{name}: takes no value: give {name} alone"
        return f"{name}: {problem}"
    if m := re.fullmatch(r"the following arguments are required: (.*)", message):
        return f"{m[1]}: missing: give {m[1]} ({see})"
    if m := re.fullmatch(r"ambiguous option: (\S+) could match (.*)", message):
        return f"{m[1]}: ambiguous: use one of {m[2]}"
    return f"{message}: {see}"


def build_parser() -> Parser:
    parser = Parser(prog="python -m mirrorlab", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command")
    for add, _ in COMMANDS.values():
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        a, extra = parser.parse_known_args(argv)
        if a.command is None:
            raise MirrorlabError(f"no command given: choose one of {', '.join(COMMANDS)} (see `{parser.prog} --help`)")
        if extra:
            raise MirrorlabError(f"{extra[0]}: {a.command} takes no such argument: use "
                                 f"`{parser.prog} {a.command} --help` to list what it takes")
        return COMMANDS[a.command][1](a)
    except MirrorlabError as e:
        print(f"mirrorlab: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
