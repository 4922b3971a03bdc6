"""The planning core: NURBS geometry, LSHADE-COP and the online replanner (``planner``, made of
``progress``, ``traffic`` and ``acceptance``).

Public API (kept stable): ``from companion.planning import NurbsCurve, lshade_cop``.
Names resolve lazily so that importing one part does not pull in the others.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "NurbsCurve": "companion.planning.nurbs",
    "SampledBasis": "companion.planning.nurbs",
    "lshade_cop": "companion.planning.lshade",
    "LshadeResult": "companion.planning.lshade",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    module_name = _EXPORTS.get(name)
    if module_name is None:
        raise AttributeError(f"module 'companion.planning' has no attribute {name!r}")
    value = getattr(importlib.import_module(module_name), name)
    globals()[name] = value
    return value
