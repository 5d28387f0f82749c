"""YAML documents read with libyaml's parser when PyYAML was built with it (pure).

``yaml.safe_load`` parses in Python: a bag's 8 kB metadata.yaml takes ~20-40 ms that way and
~3-5 ms with ``yaml.CSafeLoader``, and every bag tool reads it (and run.yaml) each time it
opens a bag. Both loaders build the same objects from the same safe tags; errors are
``yaml.YAMLError`` either way.
"""

from __future__ import annotations

from typing import Any

import yaml

#: libyaml's safe loader, or PyYAML's own where libyaml is missing
SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


def safe_load(text: str | bytes) -> Any:
    """``yaml.safe_load(text)``, parsed by :data:`SAFE_LOADER`."""
    return yaml.load(text, Loader=SAFE_LOADER)
