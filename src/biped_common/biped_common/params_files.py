"""Parameter files that must apply: a ``--params-file`` that sets nothing for the node is an error.

rcl applies a file's section to a node when the section's name matches the node's fully
qualified name, with ``/*`` standing for one name component and ``/**`` for any number
(rclpy ``_populate_node_parameters_from_rcl_params``, Jazzy). Every other section is silently
ignored: a misspelt node key (``biped_simm:``) or an empty file leaves the node on its defaults,
although the user who passed the file meant it to apply. :func:`check_params_files` finds those
files; the node prints the one line and exits 2, as for a misspelt parameter
(:mod:`biped_common.params_ros`). No rclpy here: the rules are tested without ROS.
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

#: the key under which a section's parameters sit (rcl_yaml_param_parser)
PARAMS_KEY = 'ros__parameters'


class ParamsFileError(Exception):
    """A ``--params-file`` that sets nothing for the node(s); ``str()`` is the one-line message."""

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f'error: --params-file {path}: {reason}')


def params_file_arguments(argv: Sequence[str]) -> list[str]:
    """The files of ``--params-file FILE`` in the ROS arguments of ``argv``, in order.

    ROS arguments run from each ``--ros-args`` to the next ``--`` (or the end), as rcl reads
    them; a ``--params-file`` outside them is not rcl's.
    """
    files: list[str] = []
    inside = False
    tokens = list(argv)
    i = 0
    while i < len(tokens):
        token = tokens[i]
        if token == '--ros-args':
            inside = True
        elif token == '--':
            inside = False
        elif inside and token == '--params-file' and i + 1 < len(tokens):
            files.append(tokens[i + 1])
            i += 1
        i += 1
    return files


def sections(data: Any, prefix: str = '') -> list[tuple[str, Any]]:
    """``(node name, parameters)`` of every section of a parsed params file, in file order.

    A section is a mapping holding ``ros__parameters``; the keys above it, joined by ``/``, are
    its node name (rcl reads ``ns: {node: {ros__parameters: ...}}`` as ``ns/node``).
    """
    found: list[tuple[str, Any]] = []
    if not isinstance(data, dict):
        return found
    for key, value in data.items():
        name = f'{prefix}/{key}' if prefix else str(key)
        if isinstance(value, dict) and PARAMS_KEY in value:
            found.append((name, value[PARAMS_KEY]))
        elif isinstance(value, dict):
            found.extend(sections(value, name))
    return found


def section_applies(section: str, node_fqn: str) -> bool:
    """Whether rcl applies section ``section`` to the node ``node_fqn`` (``/ns/name``).

    The name gets a leading ``/``; then ``/*`` matches one component ``/\\w+`` and ``/**`` any
    number of them (rclpy turns ``/*`` into ``(/\\w+)`` and matches the whole name).
    """
    name = section if section.startswith('/') else '/' + section
    try:
        return re.fullmatch(name.replace('/*', r'(/\w+)'), node_fqn) is not None
    except re.error:     # not a node name rcl could match either
        return False


def _short(fqn: str) -> str:
    return fqn.rsplit('/', 1)[-1]


def check_params_file(path: str, data: Any, node_fqns: Sequence[str]) -> None:
    """Raise :class:`ParamsFileError` unless the parsed file ``data`` sets a parameter of at
    least one of the nodes ``node_fqns`` (fully qualified names of the process's nodes).

    An empty file, a file without a section for any of them (neither its name nor a wildcard
    such as ``/**``), or whose sections for them are all empty, is an error; a section name
    close to a node's name is named as its likely misspelling.
    """
    found = sections(data)
    names = ' or '.join(f"'{_short(f)}'" for f in node_fqns)
    if not found:
        what = 'the file is empty' if not data else f"it has no '{PARAMS_KEY}' section"
        raise ParamsFileError(path, f'{what}: it sets no parameter of node {names}')
    applying = [params for section, params in found
                if any(section_applies(section, fqn) for fqn in node_fqns)]
    if applying and not any(applying):
        raise ParamsFileError(path, f'its section for node {names} sets no parameter')
    if applying:
        return
    keys = [section for section, _ in found]
    hint = ''
    for key in keys:
        close = difflib.get_close_matches(key.lstrip('/'), [_short(f) for f in node_fqns],
                                          n=1, cutoff=0.6)
        if close:
            hint = f": did you mean '{close[0]}'?"
            break
    listed = ', '.join(f"'{k}'" for k in keys)
    raise ParamsFileError(path, f"no section for node {names} (nor '/**'), only {listed}{hint}")


def check_params_files(argv: Sequence[str], node_fqns: Iterable[str]) -> None:
    """:func:`check_params_file` for every ``--params-file`` of ``argv``.

    A file that cannot be read or parsed is left to rcl, which has refused it already.
    """
    fqns = list(node_fqns)
    for path in params_file_arguments(argv):
        try:
            data = yaml.safe_load(Path(path).read_text())
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            continue
        check_params_file(path, data, fqns)
