"""Impedance controller with heel-strike modulation and a computed-torque baseline."""
