"""Poincare-map rollouts, regression (H.12)-(H.14) and the rollout dataset cache (App. H)."""
