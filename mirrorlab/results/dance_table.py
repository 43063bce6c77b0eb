"""The dance's table: each body's tracker on dance_a and dance_b, from the true targets and from pictures.

A row (:class:`DanceRow`) is a shipped tracker on one clip at one speed, measured by the dance's protocol
(:func:`mirrorlab.dance.perform.follow`: the clip retargeted onto the tracker's own body, a new target every frame,
two cycles, exact). Beside it, on the same path and frames: a tracker exactly one frame behind (the baseline a
dance is held to), the body's own controller run without learning (what the body and path allow), and the path's
likeness (its wrists against the human's, and against the nearest pose of each frame taken on its own).
:func:`dance_table` evaluates the rows, :func:`dance_lines` prints them as ``figures/results.md`` shows them.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from mirrorlab.control.ceiling import CommandFollower
from mirrorlab.core.paths import DATA
from mirrorlab.dance import perform as dance
from mirrorlab.dance.ceiling import torso_ceiling
from mirrorlab.evaluation.lead import DANCE_LEAD, HUMANOID_LEAD, THESIS_DANCE_LEAD
from mirrorlab.learning.loaders import load_policy
from mirrorlab.results.provenance import named

CLIPS = ("dance_a", "dance_b")
"""the two dances of DeepMimic's clips"""
READERS = {"humanoid": "humanoid-human-understanding/best.pt", "pepper": "pepper-human-understanding/best.pt"}
"""under ``data/``: the network that reads the human's picture in each agent's mirror (``--targets understand``)"""


@dataclass(frozen=True)
class DanceRow:
    """One tracker on one clip at one speed."""

    title: str
    """the body and the policy, as the table names them (a controller that helped make it is added)"""
    checkpoint: str
    """under ``data/``: ``humanoid-dance-tracking/last.pt``"""
    clip: str
    speed: float
    targets: str = "ground-truth"
    """"understand": the targets the human-understanding network reads from the human's picture"""
    lead: float | None = None
    path: str = "frame-by-frame"
    """the torso's target path (:data:`mirrorlab.human.motion.PATHS`); Pepper's is always the whole clip's"""

    @property
    def agent(self) -> str:
        return "pepper" if self.checkpoint.startswith("pepper") else "humanoid"

    def command(self) -> str:
        """The command that prints this row."""
        return (f"python -m mirrorlab dance data/{self.checkpoint} --clip {self.clip} --speed {self.speed:g}"
                + (f" --lead {self.lead:g}" if self.lead is not None else "")
                + (f" --path {self.path}" if self.agent == "humanoid" else "")
                + (f" --targets understand --understanding data/{READERS[self.agent]}"
                   if self.targets == "understand" else ""))


TRACKERS = (("the dance's torso (64 N m), the dance's tracker", "humanoid-dance-tracking/last.pt", (1.0, 0.5),
             DANCE_LEAD or None, "whole-clip", False),
            ("the thesis's torso (16 N m), the dance's tracker", "humanoid-thesis-dance-tracking/last.pt", (0.25,),
             THESIS_DANCE_LEAD or None, "whole-clip", False),
            ("the thesis's torso (16 N m), Table 10's tracker", "humanoid-tracking/last.pt", (0.25,), HUMANOID_LEAD,
             "whole-clip", True),
            ("Pepper at the thesis's 10 % of max speed, Table 10's tracker", "pepper-tracking/last.pt", (0.5,), None,
             "frame-by-frame", True))
"""(title, checkpoint under data/, clip speeds, lead, path, from pictures too): the trackers the dance's table runs.
The thesis's torso runs at 0.25x, the fastest at which its motors (4 rad/s) can follow a dance's path; Pepper at
0.5x, the thesis's joint speeds. The dance's trackers (recipes ``humanoid-dance-tracking`` and
``humanoid-thesis-dance-tracking``) read joint angles, and the torso's reader of the human reads key points
(:data:`READERS`), so they have no rows from pictures"""

DANCE_ROWS = tuple(DanceRow(title, ckpt, clip, speed, targets, lead, path)
                   for title, ckpt, speeds, lead, path, pictures in TRACKERS for clip in CLIPS for speed in speeds
                   for targets in ("ground-truth", "understand")[:2 if pictures else 1])


@lru_cache(maxsize=None)
def _body_allows(checkpoint: str, clip: str, speed: float, path: str, data: str) -> dict:
    """What the row's body and path allow without learning: its controller's wrist error (mm), and the path's
    likeness (the body at its targets against the human, mm) with the nearest pose of each frame's."""
    ckpt = load_policy(Path(data) / checkpoint)[1]
    body = dance.body_of(ckpt)
    if ckpt["env"] == "pepper":
        controller = dance.follow(CommandFollower(), ckpt, clip, speed)["wrist_error_mm"]
        return {"controller_wrist_mm": controller, "path_vs_human_mm": dance.retarget_loss(
            dance.clip_sequence(clip, body, speed, 2)[1])["wrist_mm"], "nearest_vs_human_mm": None}
    controller = torso_ceiling(clip, speed, body=ckpt["env_kwargs"].get("body", "thesis"), path=path)
    nearest = dance.clip_sequence(clip, body, speed, 2, path="nearest")[1]
    return {"controller_wrist_mm": controller["wrist_error_mm"],
            "path_vs_human_mm": dance.retarget_loss(dance.clip_sequence(clip, body, speed, 2, path=path)[1])["wrist_mm"],
            "nearest_vs_human_mm": dance.retarget_loss(nearest)["wrist_mm"]}


def dance_row(row: DanceRow, data: str | Path | None = None) -> dict:
    """One row's measures (:func:`mirrorlab.dance.perform.follow`'s, with what the body allows), or None when its
    checkpoint did not ship."""
    data = Path(data) if data is not None else DATA
    if not (data / row.checkpoint).exists():
        return None
    policy, ckpt = load_policy(data / row.checkpoint)
    reader = data / READERS[row.agent] if row.targets == "understand" else None
    if reader is not None and not reader.exists():
        return None
    result = dance.follow(policy, ckpt, row.clip, row.speed, targets=row.targets, understanding=reader,
                          lead=row.lead, path=row.path)
    return {"title": row.title, "checkpoint": row.checkpoint, "command": row.command(), **result,
            **_body_allows(row.checkpoint, row.clip, row.speed, row.path, str(data))}


def dance_table(rows=DANCE_ROWS, data: str | Path | None = None) -> list[dict]:
    """Every row's :func:`dance_row` that shipped, in order."""
    return [r for r in (dance_row(row, data) for row in rows) if r is not None]


def dance_lines(results: list[dict]) -> list[str]:
    """The dance's section of ``figures/results.md``."""
    def mm(x):
        return "-" if x is None else f"{x:.1f}"

    lines = ["", "## The dance: a human's motion capture as moving targets", "",
             "Each tracker on DeepMimic's dance_a and dance_b, retargeted onto its own body, a new target every "
             "frame, 2 cycles, agents from seed 1, exact; scored after the first 20 frames. Wrist: the mean "
             "wrist error (mm) against the body at its targets. One frame behind: a tracker exactly one frame "
             "late, on the same path and frames. Controller: the body's own controller with no learning (the "
             "torso's computed torque, Pepper's gain-1 command follower): what the body and path allow. Path vs "
             "human: the body at its targets against the human's wrists (moved onto its shoulders, at its "
             "lengths), and the same for each frame's nearest pose taken on its own (the likeness a "
             "continuous path pays). From pictures: the targets the human-understanding network reads from the "
             "human's picture (none for the dance's trackers, which read joint angles, where the torso's reader "
             "reads key points). The tables' bodies are the thesis's; the dance's torso is named so.", "",
             "| tracker | clip | speed | targets | wrist mm | one frame behind mm | ratio | lag | controller mm | "
             "path vs human mm | nearest vs human mm |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        behind = r["one_frame_behind"]["wrist_error_mm"]
        title = named(r["title"], Path(r["checkpoint"]).parent.name)
        lines.append(f"| {title} | {r['clip']} | {r['speed']:g}x | {r['targets']} | {mm(r['wrist_error_mm'])} | "
                     f"{mm(behind)} | {r['wrist_error_mm'] / behind:.2f} | {r['lag_frames']} | "
                     f"{mm(r['controller_wrist_mm'])} | {mm(r['path_vs_human_mm'])} | {mm(r['nearest_vs_human_mm'])} |")
    lines += ["", "Each row is printed by `python -m mirrorlab dance data/CHECKPOINT --clip CLIP --speed S "
              "[--lead K] [--path whole-clip] [--targets understand --understanding READER]`, with the "
              "checkpoints " + ", ".join(f"`data/{c}`" for c in dict.fromkeys(r["checkpoint"] for r in results))
              + "; the readers " + ", ".join(f"`data/{p}`" for p in READERS.values()) + "."]
    return lines
