"""Ground height profile: flat, or piecewise constant with steps (the paper's uneven ground).

The paper's second simulation walks onto ground 1 cm lower at the 2nd gait and 2 cm higher than
that at the 3rd; with a profile of steps ``(x_start, height)`` this is e.g.
``GroundProfile(((0.15, -0.01), (0.35, 0.01)))``. Only the vertical pad law sees the ground: a
step edge is not a wall (the pad points are the only contact geometry and they push vertically).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field
from math import isfinite
from typing import Sequence


@dataclass(frozen=True)
class GroundProfile:
    """Piecewise-constant ground height ``z = height(x)`` [m].

    Attributes
    ----------
    steps : tuple of (x_start [m], height [m])
        Sorted by strictly increasing ``x_start``; the height holds for ``x >= x_start`` until
        the next step. Before the first step the ground is at 0.
    """

    steps: tuple[tuple[float, float], ...] = ()
    _starts: tuple[float, ...] = field(init=False, repr=False, compare=False)
    _heights: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        steps = tuple((float(x), float(z)) for x, z in self.steps)
        for i, (x, z) in enumerate(steps):
            if not (isfinite(x) and isfinite(z)):
                raise ValueError(f'GroundProfile.steps[{i}] = ({x!r}, {z!r}) must be finite')
            if abs(z) > 1.0:
                raise ValueError(
                    f'GroundProfile.steps[{i}] height {z!r} m is beyond +-1 m (units are metres)')
            if i and x <= steps[i - 1][0]:
                raise ValueError(
                    f'GroundProfile.steps must have strictly increasing x_start, got {x!r} '
                    f'after {steps[i - 1][0]!r}')
        object.__setattr__(self, 'steps', steps)
        object.__setattr__(self, '_starts', tuple(x for x, _ in steps))
        object.__setattr__(self, '_heights', (0.0,) + tuple(z for _, z in steps))

    @classmethod
    def from_lists(cls, x_starts: Sequence[float], heights: Sequence[float]) -> 'GroundProfile':
        """Build from two parallel lists (the form a ROS parameter file can hold).

        Raises
        ------
        ValueError
            If the lists differ in length or the values are invalid (see the class).
        """
        x_starts, heights = list(x_starts), list(heights)
        if len(x_starts) != len(heights):
            raise ValueError(
                f'ground step lists differ in length: {len(x_starts)} x_start values, '
                f'{len(heights)} heights')
        return cls(tuple(zip(x_starts, heights)))

    @property
    def is_flat(self) -> bool:
        """True if the ground is z = 0 everywhere."""
        return all(z == 0.0 for _, z in self.steps)

    def height(self, x: float) -> float:
        """Ground height [m] at horizontal position ``x`` [m]."""
        if not self._starts:
            return 0.0
        return self._heights[bisect_right(self._starts, x)]
