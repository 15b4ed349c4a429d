"""Evaluation: seeded episodes of any agent (`episodes`), the main job, result tables and plots."""
