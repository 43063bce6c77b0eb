"""The results tables' rows: which recipe's result each evaluates, and how.

Table 8 has two columns of mirrorlab's results: the recipe a row names (today's, kickstarted by the body's
controller where :mod:`mirrorlab.results.provenance` says so) and :attr:`Row.reward_alone`, the thesis's method,
learned from the reward with no hand-written controller anywhere in its chain.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

@dataclass(frozen=True)
class Row:
    """One row of a results table: a recipe's result, evaluated on every seed it was made on."""

    table: str
    """"8" (Table 8 and the humanoid's reward comparison), "7" (the rewards) or "6" (Pepper)"""
    title: str
    recipe: str
    thesis: str
    """the thesis's result, as text (Table 8: "119/123 (96.7 %)")"""
    targets: str = "ground-truth"
    """where the target state comes from at test time; "understand" reads it with the recipe's
    seed of :data:`UNDERSTANDING`"""
    poses: int = 1000
    """test poses (1,000 for a headline row: a 1,000-pose rate spreads by about 0.3 points at 99 %)"""
    hurray: int = 0
    """tries at Pepper's hurray pose (Table 6), besides the random poses"""
    reward_alone: str | None = None
    """Table 8: the recipe of the row's reward-alone column (no controller in its chain), evaluated the same way"""
    alone_of: str | None = None
    """a row of :func:`reward_alone_rows`: the title of the row whose reward-alone column it fills"""


STATIC_TARGET_POSES = 20
"""random test poses for Table 6's runs 0 and 1, which trained on the hurray pose alone: what they were made for is
the hurray column; the random poses only show that nothing else was learned (none of 100 reached, every one of them
tried for the full 300 frames of Pepper's physics: about 5 % of ``make reproduce``'s CPU for two zeros)"""

UNDERSTANDING = {"reacher": "reacher-understanding"}
"""the recipe of each agent's understanding network"""

ROWS = [
    Row("8", "Reacher, modular, ground-truth target states", "reacher-modular", "119/123 (96.7 %)",
        reward_alone="reacher-modular-reward-alone"),
    Row("8", "Reacher, modular, understanding-predicted targets", "reacher-modular", "115/121 (95.0 %)",
        targets="understand", reward_alone="reacher-modular-reward-alone"),
    Row("8", "Reacher, semi-modular, ground truth", "reacher-semi-modular", "94/98 (95.9 %)",
        reward_alone="reacher-semi-modular-reward-alone"),
    Row("8", "Reacher, semi-modular, understanding", "reacher-semi-modular", "86/91 (94.5 %)", targets="understand",
        reward_alone="reacher-semi-modular-reward-alone"),
    Row("8", "Reacher, combined", "reacher-combined", "85/95 (89.5 %)", reward_alone="reacher-combined-reward-alone"),
    Row("8", "Humanoid, modular, ground truth (velocity reward)", "humanoid-modular",
        "0/34 (0.0 %)", reward_alone="humanoid-modular-reward-alone"),
    Row("8", "Humanoid, velocity reward (the reward comparison)", "humanoid-velocity", "0/34 (0.0 %)", poses=100),
    Row("8", "Humanoid, velocity reward with movement cost", "humanoid-velocity-costs", "0/34 (0.0 %)", poses=100),
    Row("8", "Humanoid, absolute reward", "humanoid-absolute", "0/34 (0.0 %)", poses=100),
    Row("7", "Reacher, absolute reward", "reacher-absolute", "video only", poses=100),
    Row("7", "Reacher, velocity reward", "reacher-velocity", "chosen: the most useful in the videos", poses=100),
    Row("7", "Reacher, velocity reward with costs", "reacher-velocity-costs", "video only", poses=100),
    Row("6", "run 0: absolute reward, static hurray target", "pepper-run0", "300,000 frames, 6.5 h: not reported as "
        "reached", poses=STATIC_TARGET_POSES, hurray=10),
    Row("6", "run 1: velocity reward, static hurray target", "pepper-run1", "550,000 frames, 11.5 h: reached "
        "approximately, oscillating", poses=STATIC_TARGET_POSES, hurray=10),
    Row("6", "run 2: velocity reward, random targets", "pepper-run2", "800,000 frames, 16.0 h: never reached; "
        "hovered at a potential of about 1", poses=100, hurray=10),
    Row("6", "random poses: the action mean zero at the target", "pepper-random", "(never reached random poses)",
        hurray=10),
]
"""every row of the retrained tables, in the order they are written"""


def reward_alone_rows(rows=ROWS) -> list[Row]:
    """Table 8's reward-alone column as rows of their own, evaluated as the rows they belong to are: each row's
    :attr:`Row.reward_alone` recipe, on the same test poses and targets."""
    return [replace(r, title=f"{r.title}, the reward alone", recipe=r.reward_alone, reward_alone=None,
                    alone_of=r.title) for r in rows if r.reward_alone]


EVALUATED_ROWS = ROWS + reward_alone_rows()
"""every row ``reproduce`` evaluates: the tables' rows, then Table 8's reward-alone column"""
