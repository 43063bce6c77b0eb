"""Figures: training curves (like the thesis's Figures 17-21) and potential traces (Figure 25).

Every function writes a PNG (and returns the matplotlib figure), using the
non-interactive Agg backend when no display is set, so it works in scripts,
CI and notebooks alike.
"""
from __future__ import annotations

import io
import math
import os
from pathlib import Path

import matplotlib
from PIL import Image

from mirrorlab.evaluation.tracking import REACHED_FROM, SKIP_FRAMES


def _in_ipython() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:
        return False
    return get_ipython() is not None


if not os.environ.get("DISPLAY") and not _in_ipython():
    matplotlib.use("Agg")  # scripts and CI: files only, no window
import matplotlib.pyplot as plt  # noqa: E402


def compact_png_bytes(png: bytes) -> bytes:
    """A PNG re-encoded with a palette of 256 colours. figures/ and the chapters' stored outputs ship in every
    clone: a plot's few colours and their antialiased edges, or a rendered frame, look the same in a palette and
    take a third of the bytes of full colour (figures/'s 50 PNGs: 3.4 MB -> 1.2 MB)."""
    image = Image.open(io.BytesIO(png))
    if image.mode == "P":  # in a palette already: as it is
        return png
    out = io.BytesIO()
    image.convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT).save(out, "PNG", optimize=True)
    return out.getvalue()


def compact_png(path: str | Path) -> None:
    """The PNG file at ``path`` re-encoded in place by :func:`compact_png_bytes`."""
    Path(path).write_bytes(compact_png_bytes(Path(path).read_bytes()))


def _save(fig, path):
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120, bbox_inches="tight")
        if Path(path).suffix == ".png":
            compact_png(path)
    return fig


def training_curve(rows: list[dict], path=None, title: str = "training"):
    """Mean episode reward and periodic test score against frames, from ``read_log`` rows."""
    fig, ax = plt.subplots(figsize=(7, 4))
    frames = [r["frames"] for r in rows]
    mean = [r["episode_reward_mean"] for r in rows]
    std = [r["episode_reward_std"] for r in rows]
    ax.plot(frames, mean, label="mean episode reward (training)", color="tab:blue")
    lo = [m - s for m, s in zip(mean, std)]
    hi = [m + s for m, s in zip(mean, std)]
    ax.fill_between(frames, lo, hi, alpha=0.2, color="tab:blue")
    tests = [(r["frames"], r["test_score"]) for r in rows if not math.isnan(r["test_score"])]
    if tests:
        ax.plot(*zip(*tests), "o-", label="periodic test (5 episodes)", color="tab:orange")
    ax.set_xlabel("frames")
    ax.set_ylabel("episode reward")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(fig, path)


def potential_plot(result, path=None, title: str = "potential", threshold: float | None = None, max_poses: int = 10,
                   unit: str = "m"):
    """Potential per frame for the first ``max_poses`` poses of a pose evaluation (like Figure 25).

    ``unit``: the potential's, for the y axis: metres for key points (the reacher, the humanoid),
    "rad" for joint angles (Pepper).
    """
    threshold = result.settings.get("threshold", 0.1) if threshold is None else threshold
    fig, ax = plt.subplots(figsize=(7, 4))
    t0 = 0
    for i, trace in enumerate(result.traces[:max_poses]):
        color = "tab:green" if result.frames_to_reach[i] is not None else "tab:red"
        ax.plot(range(t0, t0 + len(trace)), trace, color=color, lw=1.2)
        if i:  # a new target; purple and dash-dotted, so that it stands out from the grid
            ax.axvline(t0, color="tab:purple", ls="-.", lw=1, label="new target" if i == 1 else None)
        t0 += len(trace)
    ax.axhline(threshold, color="black", ls="--", lw=1, label=f"threshold {threshold} {unit}")
    ax.set_xlabel("frame (green: pose reached, red: missed)")
    ax.set_ylabel(f"potential D ({unit})")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)


def tracking_plot(result, path=None, title: str = "tracking", sequence: int = 0, unit: str = "m"):
    """Potential per frame of one sequence of a tracking evaluation (:class:`mirrorlab.evaluation.tracking.TrackingEvaluation`),
    like Figure 25: the threshold dashed, the first frames left out of the metrics shaded, and, for n >= 10,
    a dash-dotted line at every new target."""
    trace = result.potential[sequence]
    fig, ax = plt.subplots(figsize=(7, 4))
    frames = range(1, len(trace) + 1)
    ax.plot(frames, trace, color="tab:blue", lw=1.2, label=f"sequence {sequence}")
    ax.axvspan(0, SKIP_FRAMES, color="0.85", label=f"first {SKIP_FRAMES} frames (not counted)")
    if result.moving >= REACHED_FROM:
        for t in range(result.moving, len(trace), result.moving):
            ax.axvline(t + 0.5, color="tab:purple", ls="-.", lw=0.5)
    ax.axhline(result.threshold, color="black", ls="--", lw=1, label=f"threshold {result.threshold} {unit}")
    ax.set_xlabel(f"frame (a new target every {result.moving})")
    ax.set_ylabel(f"potential D ({unit})")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    return _save(fig, path)
