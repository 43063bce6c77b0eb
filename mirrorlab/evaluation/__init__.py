"""Evaluation: still target poses (Table 8's protocol) and moving targets (the tracking measures and protocol, the lead)."""
