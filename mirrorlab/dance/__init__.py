"""The dance: a policy on a motion-capture clip, its baselines and its measures."""
