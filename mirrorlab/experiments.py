"""The thesis's experiments as data: what was run, what it scored, and mirrorlab's run of it.

Each :class:`Experiment` names the shipped run folder in ``data/`` (made by
the command in ``train``) and the thesis's result to set beside it. ``make
reproduce`` evaluates every experiment whose checkpoint ships. Later
chapters add rows here (semi-modular, combined, humanoid, Pepper).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Experiment:
    name: str
    """short id, also the run folder's name under data/"""
    title: str
    """the row's label, as in the thesis's Table 8"""
    env: str
    approach: str
    targets: str
    """"ground-truth" or "understand": where the target state comes from at test time"""
    thesis_reached: int
    thesis_attempted: int
    train: str
    """the command that made the shipped checkpoint"""
    thesis_percent: float = 0.0
    """the rate as the thesis printed it (it rounds down: 119/123 is "96.7 %")"""
    thesis_frames: int = 5_000_000

    @property
    def thesis_rate(self) -> float:
        return self.thesis_reached / self.thesis_attempted


TABLE_8 = [
    Experiment(
        name="reacher-modular",
        title="Reacher, modular, ground-truth target states",
        env="reacher", approach="modular", targets="ground-truth",
        thesis_reached=119, thesis_attempted=123, thesis_percent=96.7,
        train="python -m mirrorlab train --env reacher --approach modular --preset tuned "
              "--frames 1000000 --seed 0 --out data/reacher-modular",
    ),
]
"""Table 8's rows that mirrorlab ships so far"""
