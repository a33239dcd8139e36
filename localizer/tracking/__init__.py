"""Tracking through motion: a guaranteed set-membership observer (METHOD.md §4)."""
