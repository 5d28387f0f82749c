"""Phases and heel strikes rebuilt from ``/foot_contacts`` for a bag that lacks them (pure).

The gait-phase node is a shell around :class:`biped_gait_phase.detector.GaitPhaseDetector`:
fed the same samples (stamp ``ns / 1e9``, load = heel + toe vertical pad force, in the order of
the bag) with the same parameters, the detector gives the same ``/gait_phase`` and
``/heel_strike`` the node published. The parameters are the node's from ``run.yaml`` where
recorded, else the detector's defaults (which the node uses then too).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from biped_bag.bagio import BagError
from biped_gait_phase.detector import DetectorParams, GaitPhaseDetector

NODE = 'biped_gait_phase'


def detector_params_of_run(info: dict[str, Any], path: Path | str = 'run.yaml'
                           ) -> DetectorParams:
    """The run's :class:`DetectorParams`: the node's parameters in ``run.yaml`` over the
    defaults. BagError naming the key for a value that is no number or out of range."""
    block = ((info.get('parameters') or {}).get(NODE) or {}).get('ros__parameters') or {}
    where = f'parameters.{NODE}.ros__parameters'
    values = {}
    for f in dataclasses.fields(DetectorParams):
        if f.name not in block:
            continue
        value = block[f.name]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise BagError(f'{path}: {where}.{f.name} = {value!r} is not a finite number')
        values[f.name] = float(value)
    try:
        return DetectorParams(**values)
    except ValueError as err:
        raise BagError(f'{path}: {where}: {err}') from None


def recompute_phases(stamps_ns: np.ndarray, force: np.ndarray, params: DetectorParams
                     ) -> tuple[np.ndarray, list[tuple[str, str]], list[tuple[str, float, float]]]:
    """Run the detector over a recorded ``/foot_contacts`` series.

    Parameters
    ----------
    stamps_ns : (n,) int
        Header stamps [ns], in the order of the bag.
    force : (n, 4)
        Vertical pad forces l_heel, l_toe, r_heel, r_toe [N].

    Returns
    -------
    phase_t : (m,) float
        Stamp [s] of every accepted sample (what the node publishes a /gait_phase for).
    phase : list of (left, right) phase names, one per accepted sample.
    strikes : list of (leg, t_strike_s, load_n), as on /heel_strike.
    """
    det = GaitPhaseDetector(params)
    phase_t, phase, strikes = [], [], []
    for ns, f in zip(stamps_ns.tolist(), force.tolist()):
        out = det.update(ns / 1e9, f[0] + f[1], f[2] + f[3])   # as the node: foot_loads
        if not out.accepted:
            continue
        phase_t.append(ns * 1e-9)   # as analyze reads a /gait_phase stamp
        phase.append((out.legs['left'].phase.value, out.legs['right'].phase.value))
        strikes.extend((s.leg, s.t_strike, s.load_n) for s in out.heel_strikes)
    return np.array(phase_t), phase, strikes
