"""Command-line helpers shared by the biped-* tools (no ROS import)."""

from __future__ import annotations

import argparse
import math


def finite_float(text: str) -> float:
    """argparse ``type`` for a float option: a finite number, else the usual one-line usage
    error (``biped-play: error: argument --rate: 'nan' is not a finite number``, exit 2).

    ``float()`` alone accepts ``nan`` and ``inf``, which pass every ``<=`` range check and then
    loop forever, sleep for ever or raise deep inside (seen: ``--duration nan`` recorded for
    ever, ``--start nan`` raised a traceback).
    """
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value
