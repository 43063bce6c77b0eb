"""The command line: ``python -m mirrorlab COMMAND ...`` (or ``mirrorlab COMMAND``).

Commands:
  train      train an approach on an env with PPO (progress bar, CSV log, checkpoints, --resume)
  evaluate   pose evaluation of a checkpoint (JSON with --json, else a short table)
  dataset    make the understanding dataset (pictures of the agent's own poses and their states)
  understand train the understanding network on a dataset (progress bar, log.csv, best.pt, --resume)
  poses      write a pose set (poses visited under random movement) to a .npz file
  reproduce  evaluate the shipped checkpoints and write the results table and figures
  student-copy  write the notebooks with their solutions replaced by `raise NotImplementedError()`
  serve-pepper  serve the simulated Pepper as NAOqi services (ALMotion, ALRobotPosture, ALVideoDevice)
  drive      run a trained Pepper policy on whatever answers NAOqi at a URL (serve-pepper or a robot)

A mistake in the input ends with one line on stderr naming the problem and the fix.
"""
from __future__ import annotations

import argparse
import json
import sys


def _add_train(sub):
    p = sub.add_parser("train", help="train with PPO")
    p.add_argument("--env", default="reacher", help="agent: reacher (default), humanoid or pepper")
    p.add_argument("--approach", default="modular", help="network approach: modular (default), semi-modular or combined")
    p.add_argument("--preset", default="tuned", help="PPO preset: tuned (default) or thesis")
    p.add_argument("--frames", type=int, default=1_000_000, help="total environment frames (all envs together)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--reward", default="velocity", help="absolute, velocity (default), velocity-costs, or velocity-hold (mirrorlab's: a bonus for frames within the threshold)")
    p.add_argument("--targets", default="visited", help="visited (default), balanced (visited poses, rare ones drawn more often) or uniform target sampling")
    p.add_argument("--features", default=None,
                   help="what the state and target are made of: the agent's own (default), key_points or "
                        "joint_angles (e.g. a joint-space teacher for the humanoid)")
    p.add_argument("--out", required=True, help="run folder (log.csv, last.pt, best.pt)")
    p.add_argument("--resume", action="store_true", help="continue the run in --out from its last.pt")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a PPO setting, e.g. --set lr=1e-4 (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _add_evaluate(sub):
    p = sub.add_parser("evaluate", help="pose evaluation of a checkpoint")
    p.add_argument("checkpoint")
    p.add_argument("--poses", type=int, default=100, help="number of target poses (100)")
    p.add_argument("--seed", type=int, default=1, help="evaluation seed (targets and start poses)")
    p.add_argument("--threshold", type=float, default=0.1, help="potential under which a frame counts (0.1)")
    p.add_argument("--hold", type=int, default=50, help="consecutive frames under the threshold to reach a pose (50)")
    p.add_argument("--max-frames", type=int, default=300, help="frames per pose before moving on (300)")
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


def _add_poses(sub):
    p = sub.add_parser("poses", help="write a pose set made by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--n", type=int, default=1000, help="number of poses")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--hold", type=int, default=10, help="frames each random action is held")
    p.add_argument("--pool", choices=("train", "test"),
                   help="write the named pool instead (its own size, seed and hold; --out defaults to "
                        "data/poses/<env>-<pool>.npz, the file training and evaluation read)")
    p.add_argument("--out", help=".npz file (required without --pool)")


def _add_dataset(sub):
    p = sub.add_parser("dataset", help="make the understanding dataset by random movement")
    p.add_argument("--env", default="reacher")
    p.add_argument("--train", type=int, default=200_000, help="training pictures (200000)")
    p.add_argument("--val", type=int, default=100_000, help="validation pictures (100000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--image-size", type=int, default=40, help="picture side in pixels (40)")
    p.add_argument("--workers", type=int, default=None, help="parallel processes (default: one per core)")
    p.add_argument("--out", required=True, help="dataset folder")


def _add_understand(sub):
    p = sub.add_parser("understand", help="train the understanding network")
    p.add_argument("--dataset", required=True, help="dataset folder made by `dataset`")
    p.add_argument("--epochs", type=int, default=20)
    p.add_argument("--batch", type=int, default=1024, help="minibatch size (1024, the thesis)")
    p.add_argument("--lr", type=float, default=3e-4, help="Adam learning rate (3e-4, the thesis)")
    p.add_argument("--seed", type=int, default=0)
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
    p.add_argument("--poses", type=int, default=100)
    p.add_argument("--seed", type=int, default=2026, help="evaluation seed (not used in training)")
    p.add_argument("--hurray-tries", type=int, default=10, help="tries at Pepper's hurray pose per Table 6 run (10)")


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
    what.add_argument("--clip", help="a dance clip to follow (dance_a, ...)")
    p.add_argument("--frames", type=int, default=300, help="frames of 0.05 s (300)")
    p.add_argument("--camera", help="picture of the robot for pixel policies: a device index, a stream URL or a video file")
    p.add_argument("--crop", type=int, nargs=4, metavar=("X", "Y", "W", "H"), help="the robot's box in the camera picture")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds before a silent robot counts as hung (5)")
    p.add_argument("--user", help="NAOqi 2.9 login (nao); the password comes from $NAOQI_PASSWORD")
    p.add_argument("--rest", action="store_true", help="only rest the robot at --url now (emergency rest)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def _parse_overrides(items: list[str]) -> dict:
    from dataclasses import fields

    from mirrorlab.errors import MirrorlabError
    from mirrorlab.ppo import PPOConfig

    types = {f.name: f.type for f in fields(PPOConfig)}
    out = {}
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or key not in types:
            raise MirrorlabError(f"--set {item!r}: expected FIELD=VALUE with FIELD one of {', '.join(types)}")
        kind = types[key]
        try:
            if kind in ("bool", bool):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(value)
                out[key] = value.lower() in ("true", "1")
            elif kind in ("int", int):
                out[key] = int(value)
            elif kind in ("float", float):
                out[key] = float(value)
            else:
                out[key] = value
        except ValueError:
            raise MirrorlabError(f"--set {item!r}: {value!r} is not a valid {kind}") from None
    return out


def cmd_train(a) -> int:
    from mirrorlab.training import train

    out = train(env=a.env, approach=a.approach, preset=a.preset, frames=a.frames, seed=a.seed, out=a.out,
                resume=a.resume, reward=a.reward, targets=a.targets, overrides=_parse_overrides(a.set),
                progress=not a.no_progress, features=a.features)
    print(f"done: {out}/best.pt (best test), {out}/last.pt, {out}/log.csv")
    return 0


def cmd_evaluate(a) -> int:
    from mirrorlab.evaluation import evaluate_poses
    from mirrorlab.training import load_policy

    policy, ckpt = load_policy(a.checkpoint)
    result = evaluate_poses(policy, ckpt["env"], ckpt["env_kwargs"], poses=a.poses, seed=a.seed,
                            threshold=a.threshold, hold=a.hold, max_frames=a.max_frames, potential=a.potential,
                            pose_set=a.pose_set, targets=a.targets, deterministic=not a.stochastic,
                            progress=not a.json, understanding=a.understanding)
    summary = {"checkpoint": a.checkpoint, "env": ckpt["env"], "approach": ckpt["approach"],
               "trained_frames": ckpt["frames"], **result.summary()}
    if a.trace:
        result.save_trace(a.trace)
    if a.plot:
        from mirrorlab.plots import potential_plot

        potential_plot(result, a.plot, title=f"{ckpt['env']} {ckpt['approach']}: potential per pose")
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        width = max(len(k) for k in summary)
        for k, v in summary.items():
            print(f"{k:<{width}}  {v}")
    return 0


def cmd_poses(a) -> int:
    from mirrorlab.envs import get_agent
    from mirrorlab.errors import MirrorlabError
    from mirrorlab.poses import make_named_pool, pool_path, random_movement

    agent = get_agent(a.env)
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
    from mirrorlab.dataset import make_dataset

    out = make_dataset(a.env, a.out, train=a.train, val=a.val, seed=a.seed, image_size=a.image_size,
                       workers=a.workers)
    print(f"wrote {a.train} training and {a.val} validation pictures of {a.env} to {out}")
    return 0


def cmd_understand(a) -> int:
    from mirrorlab.understand import train_understanding

    out = train_understanding(a.dataset, a.out, epochs=a.epochs, batch=a.batch, lr=a.lr, seed=a.seed,
                              resume=a.resume, progress=not a.no_progress, network=a.network)
    print(f"done: {out}/best.pt (lowest validation error), {out}/last.pt, {out}/log.csv")
    return 0


def cmd_reproduce(a) -> int:
    from mirrorlab.reproduce import reproduce

    reproduce(data=a.data, figures=a.figures, poses=a.poses, seed=a.seed, hurray_tries=a.hurray_tries)
    return 0


def cmd_student_copy(a) -> int:
    from mirrorlab.paths import REPO
    from mirrorlab.student import make_student_copy

    written = make_student_copy(a.notebooks or REPO / "notebooks", a.out)
    print(f"wrote {len(written)} student notebooks to {a.out} ({sum(n for _, n in written)} solutions taken out)")
    return 0


def cmd_serve_pepper(a) -> int:
    from mirrorlab.naoqi.server import serve

    serve(a.listen, gui=a.gui, lockstep=a.lockstep, announce=lambda line: print(line, flush=True))
    return 0


def cmd_drive(a) -> int:
    import os

    from mirrorlab.errors import MirrorlabError
    from mirrorlab.naoqi.drive import drive, emergency_rest

    password = os.environ.get("NAOQI_PASSWORD") if a.user else None
    if a.rest:
        emergency_rest(a.url, timeout=a.timeout, user=a.user, password=password)
        print(f"rested the robot at {a.url}")
        return 0
    if not a.checkpoint:
        raise MirrorlabError("drive needs a checkpoint (a Pepper policy's best.pt), or --rest")
    summary = drive(a.checkpoint, a.url, pose=a.pose, clip=a.clip, frames=a.frames, camera=a.camera, crop=a.crop,
                    timeout=a.timeout, user=a.user, password=password,
                    report=(lambda line: None) if a.json else (lambda line: print(line, flush=True)))
    if a.json:
        print(json.dumps(summary, indent=2))
    else:
        print(", ".join(f"{k} {v}" for k, v in summary.items()))
    return 0


def main(argv: list[str] | None = None) -> int:
    from mirrorlab.errors import MirrorlabError

    parser = argparse.ArgumentParser(prog="python -m mirrorlab", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_train, _add_evaluate, _add_dataset, _add_understand, _add_poses, _add_reproduce, _add_student_copy,
                _add_serve_pepper, _add_drive):
        add(sub)
    a = parser.parse_args(argv)
    try:
        return {"train": cmd_train, "evaluate": cmd_evaluate, "poses": cmd_poses,
                "dataset": cmd_dataset, "understand": cmd_understand, "reproduce": cmd_reproduce,
                "student-copy": cmd_student_copy, "serve-pepper": cmd_serve_pepper, "drive": cmd_drive}[a.command](a)
    except MirrorlabError as e:
        print(f"mirrorlab: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
