"""Fixed-step integrator: symplectic Euler, implicit in the pad damping (plain floats).

One step of length ``dt`` solves, for the new generalized velocity ``v+`` and with point-force
directions ``d`` (unit world direction times the point Jacobian: a row ``j_d`` of ``J``),
force ``f_d``, stiffness ``S_d = -df_d/dy_d`` and damping ``D_d = -df_d/dydot_d``::

    (M + sum_d (theta dt^2 S_d + dt D_d) j_d j_d^T) v+
        = M v + dt (S^T tau - h + sum_d f_d j_d) + dt sum_d D_d (j_d . v) j_d
    q+ = q + dt v+

i.e. the pad forces are linearised about the current state, fully implicit in the velocity
(the stiff damper ``b_h`` = 1000 N s/m on a ~1 kg foot has ``dt b_h / m = 1`` at 1 ms, beyond the
explicit limit) and ``theta``-implicit in the displacement. ``theta = 0`` is the default: it
keeps the symplectic (non-dissipating) Euler treatment of the springs, which reproduces the
Hunt-Crossley restitution to 0.2 % at 1 ms where ``theta = 1`` (linearly implicit Euler) loses
18 % of the rebound velocity to numerical damping (measured, see ``docs/model.md``). Implicit
damping keeps the spring part stable as long as ``k dt^2 < 4 m_eff + 2 b dt`` per mode, which
holds with margin for the pad values of Table 2.

The matrix has the sparsity of the kinematic tree (every direction touches one branch only), so it
is factorised with Featherstone's LTDL algorithm in ``O(n d^2)`` float operations instead of a
dense solve.

References
----------
R. Featherstone, "Efficient factorization of the joint-space inertia matrix for branched
kinematic trees", Int. J. Robotics Research 24(6), 2005 (LTDL, Tables 6.3/6.4 of *Rigid Body
Dynamics Algorithms*).
"""

from __future__ import annotations

from functools import cache
from typing import Sequence


class TreeSparsity:
    """Ancestor lists of a kinematic tree given by its parent array.

    Parameters
    ----------
    parent : sequence of int
        ``parent[k] < k`` is the parent coordinate of ``k``; -1 for the root.
    """

    def __init__(self, parent: Sequence[int]) -> None:
        self.parent = tuple(int(p) for p in parent)
        ancestors = []
        for k, p in enumerate(self.parent):
            if p >= k:
                raise ValueError(f'parent[{k}] = {p} must be < {k} (regular numbering)')
            chain = []
            while p >= 0:
                chain.append(p)
                p = self.parent[p]
            ancestors.append(tuple(chain))
        #: proper ancestors of each coordinate, nearest first
        self.ancestors: tuple[tuple[int, ...], ...] = tuple(ancestors)
        #: each coordinate followed by its ancestors
        self.self_and_ancestors = tuple((k,) + a for k, a in enumerate(ancestors))
        #: unrolled ``solve(h, b)`` (:func:`make_tree_solver`) and ``matvec(h, v, f, dt)``
        self.solve = make_tree_solver(self)
        self.matvec = make_matvec(len(self.parent))

    def __len__(self) -> int:
        return len(self.parent)


def ltdl_solve_inplace(h: list[list[float]], b: list[float], tree: TreeSparsity) -> list[float]:
    """Solve ``H x = b`` for a symmetric positive definite ``H`` with tree sparsity.

    ``H = L^T D L`` (Featherstone's LTDL); only ``h[i][j]`` with ``j`` an ancestor of ``i`` (or
    ``j == i``) is read. ``h`` is overwritten with the factors, ``b`` is left alone.

    Raises
    ------
    ZeroDivisionError, ValueError
        If a pivot is not positive (``H`` not positive definite).
    """
    n = len(b)
    anc = tree.ancestors
    sanc = tree.self_and_ancestors
    for k in range(n - 1, -1, -1):
        hk = h[k]
        dkk = hk[k]
        if not dkk > 0.0:
            raise ValueError(f'LTDL pivot {k} is {dkk!r}: matrix not positive definite')
        for i in anc[k]:
            a = hk[i] / dkk
            hi = h[i]
            for j in sanc[i]:
                hi[j] -= a * hk[j]
            hk[i] = a
    x = list(b)
    for i in range(n - 1, -1, -1):
        xi = x[i]
        hi = h[i]
        for j in anc[i]:
            x[j] -= hi[j] * xi
    for i in range(n):
        x[i] /= h[i][i]
    for i in range(n):
        hi = h[i]
        s = x[i]
        for j in anc[i]:
            s -= hi[j] * x[j]
        x[i] = s
    return x


def _compile(name: str, lines: list[str]):
    namespace: dict = {}
    exec(compile('\n'.join(lines), f'<biped_sim.integrator.{name}>', 'exec'), namespace)
    return namespace[name]


def make_tree_solver(tree: TreeSparsity):
    """Straight-line code of :func:`ltdl_solve_inplace` for one tree (a few times faster).

    The sparsity pattern is fixed, so the loops of the LTDL factorisation and the two triangular
    solves are unrolled once into a Python function working on local variables (no list
    indexing, no loop overhead).

    Returns
    -------
    callable
        ``solve(h, b) -> list``: the same contract as :func:`ltdl_solve_inplace` except that
        ``h`` is only read.
    """
    n = len(tree)
    anc, sanc = tree.ancestors, tree.self_and_ancestors
    lines = ['def solve(h, b):']
    for i in range(n):
        lines.append(f'    r = h[{i}]')
        lines.append('    ' + ', '.join(f'h{i}_{j}' for j in sanc[i]) + ' = '
                     + ', '.join(f'r[{j}]' for j in sanc[i]))
    for k in range(n - 1, -1, -1):
        lines.append(f'    if not h{k}_{k} > 0.0:')
        lines.append(f'        raise ValueError("LTDL pivot {k} is " + repr(h{k}_{k}) + '
                     '": matrix not positive definite")')
        if anc[k]:
            lines.append(f'    d = 1.0 / h{k}_{k}')
        for i in anc[k]:
            lines.append(f'    a = h{k}_{i} * d')
            for j in sanc[i]:
                lines.append(f'    h{i}_{j} -= a * h{k}_{j}')
            lines.append(f'    h{k}_{i} = a')
    lines.append('    ' + ', '.join(f'x{i}' for i in range(n)) + ' = '
                 + ('b' if n > 1 else 'b[0]'))
    for i in range(n - 1, -1, -1):
        for j in anc[i]:
            lines.append(f'    x{j} -= h{i}_{j} * x{i}')
    for i in range(n):
        lines.append(f'    x{i} /= h{i}_{i}')
    for i in range(n):
        for j in anc[i]:
            lines.append(f'    x{i} -= h{i}_{j} * x{j}')
    lines.append('    return [' + ', '.join(f'x{i}' for i in range(n)) + ']')
    return _compile('solve', lines)


def make_matvec(n: int):
    """Straight-line ``(h, v, f, dt) -> h @ v + dt f`` for lists of size ``n`` (``h`` full)."""
    lines = ['def matvec(h, v, f, dt):', '    ' + ', '.join(f'v{j}' for j in range(n)) + ' = '
             + ('v' if n > 1 else 'v[0]')]
    out = []
    for i in range(n):
        lines.append(f'    r = h[{i}]')
        lines.append(f'    b{i} = ' + ' + '.join(f'r[{j}] * v{j}' for j in range(n))
                     + f' + dt * f[{i}]')
        out.append(f'b{i}')
    lines.append('    return [' + ', '.join(out) + ']')
    return _compile('matvec', lines)


def make_rank_one_update(cols: Sequence[int]):
    """Straight-line assembly of one direction into the step's linear system.

    Returns
    -------
    callable
        ``update(h, b, row, v, w, dtf, dtd) -> float`` for a Jacobian row nonzero only at
        ``cols`` (increasing, one tree branch): ``h[i][j] += w row_i row_j`` on the lower
        triangle, ``b += (dtf + dtd (row . v)) row``; returns ``row . v``.
    """
    cols = tuple(cols)
    lines = ['def update(h, b, row, v, w, dtf, dtd):']
    lines.append('    ' + ', '.join(f'j{c}' for c in cols) + ' = '
                 + ', '.join(f'row[{c}]' for c in cols))
    lines.append('    jv = ' + ' + '.join(f'j{c} * v[{c}]' for c in cols))
    lines.append('    s = dtf + dtd * jv')
    for c in cols:
        lines.append(f'    b[{c}] += s * j{c}')
        lines.append(f'    wj = w * j{c}')
        lines.append(f'    r = h[{c}]')
        for c2 in cols:
            if c2 > c:
                break
            lines.append(f'    r[{c2}] += wj * j{c2}')
    lines.append('    return jv')
    return _compile('update', lines)


def make_dot(cols: Sequence[int]):
    """Straight-line ``(row, v) -> row . v`` over the nonzero ``cols``."""
    cols = tuple(cols)
    return _compile('dot', ['def dot(row, v):',
                            '    return ' + ' + '.join(f'row[{c}] * v[{c}]' for c in cols)])


@cache
def rank_one_update(cols: tuple[int, ...]):
    """Cached :func:`make_rank_one_update` for ``cols`` (a tuple: the cache key)."""
    return make_rank_one_update(cols)


@cache
def dot(cols: tuple[int, ...]):
    """Cached :func:`make_dot` for ``cols`` (a tuple: the cache key)."""
    return make_dot(cols)


def implicit_velocity(mass_matrix: list[list[float]], generalized_force: Sequence[float],
                      v: Sequence[float], dt: float, directions: Sequence[tuple],
                      tree: TreeSparsity, theta: float = 0.0) -> list[float]:
    """New generalized velocity ``v+`` of one step (see the module docstring).

    Parameters
    ----------
    mass_matrix : list of lists, (n, n)
        ``M(q)``, full; its lower triangle is overwritten with the system matrix.
    generalized_force : sequence of float, (n,)
        ``S^T tau - h`` without the directions' forces [N, N m].
    v : sequence of float, (n,)
        Current generalized velocity.
    dt : float
        Step [s].
    directions : sequence of tuples ``(row, cols, force, stiffness, damping)``
        Linearised point-force components: Jacobian row ``j_d`` (list of n), the increasing
        indices where it may be nonzero (one tree branch), ``f_d`` [N], ``S_d = -df/dy`` [N/m]
        and ``D_d = -df/dydot`` [N s/m] at the current state.
    tree : TreeSparsity
    theta : float
        Implicitness of the stiffness term (0 symplectic Euler, 1 linearly implicit Euler).

    Returns
    -------
    list of float, (n,)
    """
    h = mass_matrix
    b = tree.matvec(h, v, generalized_force, dt)
    tdt2 = theta * dt * dt
    for row, cols, force, stiffness, damping in directions:
        rank_one_update(cols)(h, b, row, v, tdt2 * stiffness + dt * damping, dt * force,
                              dt * damping)
    return tree.solve(h, b)
