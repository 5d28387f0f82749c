"""Gait-phase node: heel strike and per-leg phase from the foot force sensors."""
