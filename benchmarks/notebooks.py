"""How long each chapter takes to run top to bottom (the course's bar: each under 3 minutes, all under 15).

Executes every notebook in ``notebooks/`` in a fresh kernel (one OpenMP thread,
as ``make test`` runs them), from the shipped data, without writing anything
back, and prints the wall time of each and the total. A measurement, not a
test: these machines are shared and noisy, so it is never asserted in CI.

    python benchmarks/notebooks.py                 # every chapter
    python benchmarks/notebooks.py 08 10           # chapters whose file names start with these
    python benchmarks/notebooks.py --json times.json
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
LIMIT_EACH_S, LIMIT_ALL_S = 180, 900


def run_notebook(path: Path, timeout: int = 600) -> float:
    """Seconds to execute ``path`` in a fresh python3 kernel, from the notebooks folder."""
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}})
    t0 = time.perf_counter()
    client.execute()
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("chapters", nargs="*", help="file-name prefixes, e.g. 08 10 (default: every notebook)")
    ap.add_argument("--json", help="write the times to this file")
    a = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    paths = sorted(p for p in NOTEBOOKS.glob("*.ipynb") if not a.chapters or p.name.startswith(tuple(a.chapters)))
    times = {}
    for p in paths:
        times[p.name] = run_notebook(p)
        flag = "" if times[p.name] < LIMIT_EACH_S else f"   over the {LIMIT_EACH_S} s bar"
        print(f"{p.name:<36} {times[p.name]:7.1f} s{flag}", flush=True)
    total = sum(times.values())
    print(f"{'all, one after another':<36} {total:7.1f} s ({'under' if total < LIMIT_ALL_S else 'over'} the "
          f"{LIMIT_ALL_S} s bar; make test runs two at a time)")
    if a.json:
        Path(a.json).write_text(json.dumps({"seconds": times, "total_s": total}, indent=2) + "\n")


if __name__ == "__main__":
    main()
