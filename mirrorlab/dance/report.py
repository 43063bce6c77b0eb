"""What the ``clip`` and ``dance`` commands report: a clip retargeted onto an agent (:func:`clip_report`),
and a policy following every clip (:func:`follow_every_clip`, one row a clip; :func:`clips_table`).

:mod:`mirrorlab.dance.perform` holds the measures; this module puts them together for one clip or many.
"""
from __future__ import annotations

from tqdm import tqdm

from mirrorlab.dance import perform
from mirrorlab.envs.body import AgentSpec
from mirrorlab.human import motion
from mirrorlab.human.clips import Clip, load_clip, resample


def clip_report(clip: Clip, agent: AgentSpec, speed: float = 1.0, hz: float | None = None,
                out: str | None = None) -> dict:
    """``clip`` retargeted onto ``agent`` at ``speed``, sampled at ``hz`` frames per second (default: the
    agent's own frame, timestep x frame skip): its length (frames, seconds), the frames outside the joint
    limits, the retargeting loss, the one-frame-behind baselines and each joint's demands (``joints``).
    ``out``: also write the target sequence there (.npz, :func:`mirrorlab.human.motion.save_sequence`)."""
    dt = 1.0 / hz if hz else agent.physics.timestep * agent.physics.frame_skip
    r = motion.retarget(resample(clip, speed=speed, dt=dt), agent)
    body = perform.body_key_points(agent.name, r.q)
    summary = {"clip": clip.name, "env": agent.name, "speed": speed, "frame_s": round(dt, 6), "frames": len(r.q),
               "seconds": round(float(r.times[-1]), 4), "clip_seconds": round(clip.duration, 4),
               "frames_outside_limits": round(float(r.clamped[:, r.driven].any(1).mean()), 4),
               "retarget_loss": perform.retarget_loss(r, body),
               "one_frame_behind": perform.behind_baseline(r, 1, body),
               "human_one_frame_behind_at_clip_scale": perform.human_behind_baseline(clip),
               "joints": perform.demands(r, agent.joints)}
    if out:
        motion.save_sequence(out, r, body=body, meta=summary)
        summary["out"] = out
    return summary


def follow_every_clip(policy, ckpt: dict, clips: list[str], speed: float = 1.0, cycles: int = 2, seed: int = 1,
                      targets: str = "ground-truth", understanding=None, lead: float | None = None,
                      progress: bool = True, path: str = "frame-by-frame") -> list[dict]:
    """:func:`mirrorlab.dance.perform.follow`'s measures of ``policy`` on each of ``clips``, a row each; a clip
    that does not loop (getup_*, backflip, ...) is played once."""
    return [perform.follow(policy, ckpt, clip, speed=speed, seed=seed, targets=targets,
                           cycles=cycles if load_clip(clip).loop == "wrap" else 1,
                           understanding=understanding, lead=lead, path=path)
            for clip in tqdm(clips, desc="clips", unit="clip", disable=not progress)]


def clips_table(rows: list[dict]) -> str:
    """:func:`follow_every_clip`'s rows as a Markdown table (errors in rad and mm, lag in frames)."""
    lines = ["| clip | cycles | frames | joint rad | elbow mm | wrist mm | wrist vs human mm | lag | within the "
             "threshold | one frame behind: wrist mm |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    lines += [f"| {r['clip']} | {r['cycles']} | {r['frames']} | {r['joint_error_rad']:.3f} | "
              f"{r['elbow_error_mm']:.1f} | {r['wrist_error_mm']:.1f} | {r['wrist_vs_human_mm']:.1f} | "
              f"{r['lag_frames']} | {100 * r['within_threshold']:.1f} % | "
              f"{r['one_frame_behind']['wrist_error_mm']:.1f} |" for r in rows]
    return "\n".join(lines)
