"""Evaluation: still target poses (Table 8's protocol) and moving targets (Table 10's measures)."""
