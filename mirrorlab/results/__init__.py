"""Results: every result as a recipe, the retrain, and make reproduce's tables and figures."""
