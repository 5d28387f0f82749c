"""The packages form layers: each imports only the packages below it, so there is no cycle.

Read from the source (every ``import`` and ``from ... import`` of every module, also the ones
inside functions), not from what happens to be imported at run time.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / 'src'

#: package -> the project packages it may import (besides itself)
ALLOWED: dict[str, set[str]] = {
    'biped_model': set(),
    'biped_common': {'biped_model'},
    'biped_sim': {'biped_model', 'biped_common'},
    'biped_gait_phase': {'biped_model', 'biped_common'},
    'biped_impedance_controller': {'biped_model', 'biped_common'},
    'biped_bag': {'biped_common'},
    'biped_analysis': {'biped_model', 'biped_common', 'biped_sim', 'biped_gait_phase',
                       'biped_impedance_controller', 'biped_bag'},
    'biped_bringup': {'biped_model', 'biped_common', 'biped_sim', 'biped_gait_phase',
                      'biped_impedance_controller', 'biped_bag', 'biped_analysis'},
}


def imported_packages(package: str) -> dict[str, set[str]]:
    """Project package -> the modules of ``package`` importing it."""
    found: dict[str, set[str]] = {}
    for path in sorted((SRC / package / package).rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split('.')[0]
                if top in ALLOWED and top != package:
                    found.setdefault(top, set()).add(path.name)
    return found


def test_every_package_is_listed():
    assert {p.name for p in SRC.iterdir() if (p / 'package.xml').exists()} == set(ALLOWED)


@pytest.mark.parametrize('package', sorted(ALLOWED))
def test_package_imports_only_the_layers_below(package):
    bad = {dep: files for dep, files in imported_packages(package).items()
           if dep not in ALLOWED[package]}
    assert not bad, f'{package} imports {bad}'


def test_the_allowed_graph_has_no_cycle():
    seen: set[str] = set()

    def visit(pkg: str, stack: tuple[str, ...]) -> None:
        assert pkg not in stack, ' -> '.join((*stack, pkg))
        if pkg not in seen:
            for dep in ALLOWED[pkg]:
                visit(dep, (*stack, pkg))
            seen.add(pkg)

    for pkg in ALLOWED:
        visit(pkg, ())
