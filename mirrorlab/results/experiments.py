"""The thesis's Table 5 as data: its networks' parameter counts, to set beside mirrorlab's.

The results tables are made from recipes (:mod:`mirrorlab.results.recipes`): each row is one recipe's
result, trained from scratch by ``python -m mirrorlab reproduce --retrain``. The fine-tune chains
that found those recipes are told, with their numbers, in docs/experiments.md.
"""
from __future__ import annotations

TABLE_5 = [
    # (network, approach or "understanding", env, thesis parameter count)
    ("Reacher coordination (modular)", "modular", "reacher", 69_379),
    ("Reacher semi-modular", "semi-modular", "reacher", 265_507),
    ("Reacher combined", "combined", "reacher", 264_483),
    ("Reacher understanding", "understanding", "reacher", 243_204),
    ("Humanoid coordination (modular)", "modular", "humanoid", 75_527),
    ("Pepper coordination (modular)", "modular", "pepper", 78_605),
]
"""Table 5's rows"""
