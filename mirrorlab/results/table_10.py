"""Table 10: the still-target policies and the tracking policies, following moving targets at n = 10, 3 and 1.

Each row (:class:`TrackingRow`) is a shipped policy on the first test sequences at one rate, measured by the
moving-target protocol (:func:`mirrorlab.evaluation.tracking.evaluate_moving`, exact); a tracker whose lead
rule picked a lead (:mod:`mirrorlab.evaluation.lead`) has its led rows too. :func:`table_10` evaluates the
rows, :func:`table_10_markdown` prints them as ``figures/results.md`` shows them.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from mirrorlab.core.paths import DATA
from mirrorlab.evaluation.lead import HUMANOID_LEAD, TRACKING_LEAD, Lead
from mirrorlab.evaluation.tracking import evaluate_moving
from mirrorlab.learning.loaders import load_policy
from mirrorlab.results.provenance import named


@dataclass(frozen=True)
class TrackingRow:
    """One row of Table 10: a shipped policy following the first ``sequences`` test sequences at one rate."""

    title: str
    checkpoint: str
    """under ``data/``: ``reacher-tracking/last.pt``"""
    moving: int
    targets: str = "ground-truth"
    """"understand": the target states the understanding network reads from every target image"""
    sequences: int = 100
    lead: float | None = None
    """frames the policy leads its target by (:class:`mirrorlab.evaluation.lead.Lead`); None: it acts as trained"""

    @property
    def agent(self) -> str:
        """"reacher", "humanoid" or "pepper": the title's first word"""
        return self.title.split(",")[0]

    def command(self, seed: int = 1) -> str:
        """The command that prints this row, agents starting from ``seed``."""
        return (f"python -m mirrorlab evaluate data/{self.checkpoint} --moving {self.moving} --sequences "
                f"{self.sequences} --seed {seed}" + (" --targets understand" if self.targets == "understand" else "")
                + (f" --lead {self.lead:g}" if self.lead is not None else ""))


TABLE_10_SEED = 1
"""the agents' start poses in Table 10 (the test sequences are the test pool's first)"""
TABLE_10_SEQUENCES = {1: 100, 3: 10, 10: 3}
"""test sequences per rate (a sequence is 300 poses, each shown n frames): 30,000, 9,000 and 9,000 frames a row"""
TABLE_10_UNDERSTOOD_SEQUENCES = {1: 30, 3: 10, 10: 3}
"""the same on understood targets: 9,000 frames at every rate. Fewer sequences at n = 1 than on the true
states: every target picture is read by the float64 understanding network, and n = 1 shows a new one every
frame, so 100 sequences would make these rows the longest job of ``make reproduce``"""

TABLE_10_POLICIES = (("reacher", "static, the reward alone (Table 7's velocity run)", "reacher-velocity/best.pt", None),
                     ("reacher", "static modular (Table 8's, taught by its controller)", "reacher-modular/last.pt",
                      None),
                     ("reacher", "tracking", "reacher-tracking/last.pt", None),
                     *((("reacher", f"tracking, leading by {TRACKING_LEAD} frame{'s' * (TRACKING_LEAD != 1)}",
                         "reacher-tracking/last.pt", TRACKING_LEAD),) if TRACKING_LEAD else ()),
                     ("humanoid", "static (Table 8's humanoid row)", "humanoid-modular/best.pt", None),
                     ("humanoid", "tracking", "humanoid-tracking/last.pt", None),
                     ("humanoid", f"tracking, leading by {HUMANOID_LEAD} frame{'s' * (HUMANOID_LEAD != 1)}",
                      "humanoid-tracking/last.pt",
                      HUMANOID_LEAD),
                     ("pepper", "static (mean zero at the target)", "pepper-random/best.pt", None),
                     ("pepper", "tracking", "pepper-tracking/last.pt", None))
"""the policies Table 10 compares: (agent, title, checkpoint under data/, lead in frames or None); a tracker whose
rule picks no lead has no led row. The reacher's still-target policy is there twice: as the thesis trained it (the
reward alone) and as Table 8's row is trained (kickstarted by the controller that closes the gap within a frame,
which makes it follow a moving target too)"""


def _rows():
    rows = []
    for targets in ("ground-truth", "understand"):
        counts = TABLE_10_SEQUENCES if targets == "ground-truth" else TABLE_10_UNDERSTOOD_SEQUENCES
        for agent, title, ckpt, lead in TABLE_10_POLICIES:
            if targets == "understand" and agent != "reacher":
                continue  # the understanding networks of the humanoid and Pepper are not made yet
            for n in (10, 3, 1):
                rows.append(TrackingRow(f"{agent}, {title}", ckpt, n, targets, counts[n], lead))
    return tuple(rows)


TABLE_10 = _rows()
"""Table 10's rows: each policy at n = 10, 3, 1 on the true target states, and the reacher's on the
understood ones"""


def table_10(rows=TABLE_10, seed: int = TABLE_10_SEED, data: str | Path | None = None,
             progress: bool = False, at_most: int | None = None) -> list[dict]:
    """Evaluate every row (:func:`evaluate_moving` on its first ``row.sequences`` test sequences, exact;
    ``at_most``: no more than that many, for a quick look); one summary dict per row, with its ``title``,
    ``checkpoint`` and the command that prints it. Rows whose checkpoint did not ship are left out."""
    data = Path(data) if data is not None else DATA
    results, loaded = [], {}
    for row in rows:
        if not (data / row.checkpoint).exists():
            continue
        if at_most is not None:
            row = replace(row, sequences=min(row.sequences, at_most))
        if row.checkpoint not in loaded:  # a policy serves several rows: load it once
            loaded[row.checkpoint] = load_policy(data / row.checkpoint)
        policy, ckpt = loaded[row.checkpoint]
        if row.lead is not None:
            policy = Lead(policy, row.lead)
        summary = evaluate_moving(policy, ckpt["env"], ckpt["env_kwargs"], moving=row.moving,
                                  sequences=row.sequences, seed=seed, targets=row.targets,
                                  progress=progress).summary()
        results.append({"title": row.title, "checkpoint": row.checkpoint, "command": row.command(seed), **summary})
    return results


def table_10_markdown(results: list[dict]) -> str:
    """Table 10's results (:func:`table_10`) as a markdown table, one line per row."""
    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    lines = ["| policy | targets | n | sequences | under 0.1 | mean potential | lag (frames) | targets reached |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        lines.append(f"| {named(r['title'], Path(r['checkpoint']).parent.name)} | {r['targets']} | {r['moving']} | {r['sequences']} | "
                     f"{pct(r['fraction_under_threshold'])} | {r['mean_potential']:.4f} | {r['lag_frames']} | "
                     f"{pct(r['targets_reached'])} |")
    return "\n".join(lines) + "\n"
