"""Bringup: walk launcher, MCAP recorder and player, analysis and figures."""
