"""Tuning by gradients and its baselines: the objective, the spec, the estimators, the searches, selection, gradient
checks and diagnosis."""
