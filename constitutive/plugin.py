"""Import a Python file as a module, without eval: used for user law files (and, through
``gdem_fracture.kernels.law_import``, for the engine's generated kernels)."""
from __future__ import annotations

import hashlib
import importlib.util
import sys
from pathlib import Path


def stable_hash(text: str) -> str:
    """8 hex digits, the same in every process (str hash() is salted per process)."""
    return hashlib.sha1(text.encode()).hexdigest()[:8]


def import_module_from_file(path: str | Path, module_name: str | None = None):
    """Import the Python file ``path`` as the module ``module_name`` (default: a name made of the
    file's stem and a hash of its absolute path); an already imported name is returned as is."""
    path = Path(path).resolve()
    name = module_name or f"gdem_user_{path.stem}_{stable_hash(str(path))}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


__all__ = ["stable_hash", "import_module_from_file"]
