"""The packages form layers: each imports only the packages below it, so there is no cycle.

The layers are the arrows of ``docs/diagrams/packages.dot`` (the picture in the docs): a package
may import the packages its arrows reach, directly or through other packages. Every ``import``
and ``from ... import`` of every module is read from the source, also the ones inside functions.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SRC = REPO / 'src'
DIAGRAM = REPO / 'docs' / 'diagrams' / 'packages.dot'


def diagram_edges() -> dict[str, set[str]]:
    """Package -> the packages it points at in the diagram (its nodes are short names)."""
    text = DIAGRAM.read_text()
    names = dict(re.findall(r'^\s*(\w+) \[label=<<b>(\w+)</b>', text, flags=re.M))
    edges: dict[str, set[str]] = {pkg: set() for pkg in names.values()}
    for a, b in re.findall(r'(\w+) -> (\w+)', text):
        edges[names[a]].add(names[b])
    return edges


def below(edges: dict[str, set[str]], package: str, stack: tuple[str, ...] = ()) -> set[str]:
    """Every package reachable from ``package``; AssertionError on a cycle."""
    assert package not in stack, 'cycle: ' + ' -> '.join((*stack, package))
    out: set[str] = set()
    for dep in edges[package]:
        out |= {dep} | below(edges, dep, (*stack, package))
    return out


def imported_packages(package: str, known: set[str]) -> dict[str, set[str]]:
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
                if top in known and top != package:
                    found.setdefault(top, set()).add(path.name)
    return found


EDGES = diagram_edges()


def test_the_diagram_names_every_package():
    assert {p.name for p in SRC.iterdir() if (p / 'package.xml').exists()} == set(EDGES)


def test_the_layers_have_no_cycle():
    for package in EDGES:
        below(EDGES, package)


@pytest.mark.parametrize('package', sorted(EDGES))
def test_package_imports_only_the_layers_below(package):
    allowed = below(EDGES, package)
    bad = {dep: sorted(files) for dep, files in imported_packages(package, set(EDGES)).items()
           if dep not in allowed}
    assert not bad, f'{package} imports {bad}, not below it in {DIAGRAM.name}'
