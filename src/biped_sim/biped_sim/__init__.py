"""Simulator node: floating-base planar biped dynamics on the paper's compliant pad model."""
