"""Agents for quad_env: analytic baselines and trained SB3 policies behind SB3's `predict`."""
