"""Import a law's scalar traction function by module name or file path (no eval)."""
from __future__ import annotations

import importlib
import sys

# the file-import helpers live with the laws (constitutive imports nothing from the engine);
# re-exported here under their old names for the engine's generated kernels and its tests
from constitutive.plugin import import_module_from_file, stable_hash as _stable_hash  # noqa: F401


def import_law_function(module_name: str, file: str | None, function: str):
    """Return the plain-Python law function ``function`` of ``module_name`` (or of ``file``)."""
    if module_name in sys.modules:
        module = sys.modules[module_name]
    elif file:
        module = import_module_from_file(file, module_name)
    else:
        module = importlib.import_module(module_name)
    obj = module
    for part in function.split("."):
        obj = getattr(obj, part)
    return obj
