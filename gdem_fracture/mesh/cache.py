"""A disk cache of the built-in generators' meshes, keyed by their parameters.

Meshing with gmsh takes seconds (the rod's tet-count search meshes several times); the
same generator with the same parameters always gives the same mesh (gmsh runs single
threaded with a fixed seed), so a second run of a scenario loads it from here instead.

* Key: sha256 of canonical JSON of the generator's name and function, all its keyword
  arguments, the gmsh version, the package version, a digest of the mesh package's source
  (``gdem_fracture/mesh/*.py``: an edited builder never returns an old mesh) and
  :data:`CACHE_FORMAT`. Arguments that are not plain JSON (or not finite) are not cached.
* Store: one ``.npz`` per mesh (points, tets, every physical group with its name, dim and
  entities, the ``source`` text, and the key), loaded with ``allow_pickle=False``; the
  loaded :class:`TetMesh` is bitwise the one the generator returned.
* Where: ``$GDEM_CACHE_DIR`` if set (``off``/``none`` turn the cache off), else
  ``$XDG_CACHE_HOME/gdem-fracture/meshes``, else ``~/.cache/gdem-fracture/meshes``.
* Never an error: a file is written atomically (temporary file + ``os.replace``); an
  unreadable, corrupt or foreign file is ignored and rewritten; a directory that cannot be
  created or written only turns caching off for that mesh.

Only generated meshes are cached (``gdem_fracture.model_builder.build_mesh``); a mesh file
is already a file.
"""
from __future__ import annotations

import functools
import hashlib
import json
import math
import os
import re
import tempfile
from pathlib import Path
from typing import Callable

import numpy as np

from gdem_fracture.mesh.tet_mesh import PhysicalGroup, TetMesh

#: bump when the stored layout or what the key covers changes: old files are then ignored
CACHE_FORMAT = 1
#: values of $GDEM_CACHE_DIR that turn the cache off
DISABLED = ("off", "none", "no", "false", "0")


def cache_dir() -> Path | None:
    """The mesh cache directory, or None when caching is off (``GDEM_CACHE_DIR=off``)."""
    given = os.environ.get("GDEM_CACHE_DIR", "").strip()
    if given:
        return None if given.lower() in DISABLED else Path(given).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "gdem-fracture" / "meshes"


def _plain(value):
    """JSON for the values a builder takes that json does not know (numpy scalars)."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not a plain value: {value!r}")


def _finite(value) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    return True


@functools.lru_cache(maxsize=1)
def _gmsh_version() -> str:
    import sys

    if "gmsh" not in sys.modules:  # the installed distribution's version: no need to load gmsh
        try:
            from importlib.metadata import version

            return version("gmsh")
        except Exception:  # gmsh not installed as a distribution (e.g. a system build)
            pass
    try:
        import gmsh

        return str(gmsh.__version__)
    except Exception:
        return "unknown"


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """sha256 of the mesh package's source files (the generators and what they call)."""
    h = hashlib.sha256()
    for p in sorted(Path(__file__).resolve().parent.glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


def cache_key(generator: str, function: str, kwargs: dict) -> str | None:
    """The key (64 hex digits) of a generated mesh, or None if its arguments are not plain JSON."""
    from gdem_fracture import __version__

    if not _finite(kwargs):
        return None
    doc = {"format": CACHE_FORMAT, "generator": generator, "function": function, "kwargs": kwargs,
           "gmsh": _gmsh_version(), "gdem_fracture": __version__, "mesh_source": _source_digest()}
    try:
        text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_plain)
    except (TypeError, ValueError):
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def cache_path(folder: Path, generator: str, key: str) -> Path:
    return folder / f"{re.sub(r'[^A-Za-z0-9_-]', '_', generator)[:40]}-{key}.npz"


def _to_arrays(mesh: TetMesh, key: str) -> dict[str, np.ndarray]:
    arrays = {"format": np.array(CACHE_FORMAT, dtype=np.int64), "key": np.array(key),
              "points": mesh.points, "tets": mesh.tets, "source": np.array(mesh.source),
              "group_names": np.array(list(mesh.groups), dtype=str),
              "group_dims": np.array([g.dim for g in mesh.groups.values()], dtype=np.int64)}
    for i, g in enumerate(mesh.groups.values()):
        arrays[f"group_{i}"] = g.entities
    return arrays


def _from_arrays(z, key: str) -> TetMesh | None:
    if not {"format", "key"} <= set(z.files) or int(z["format"]) != CACHE_FORMAT or str(z["key"]) != key:
        return None
    names = [str(s) for s in z["group_names"]]
    dims = z["group_dims"]
    if len(dims) != len(names):
        return None
    groups = {name: PhysicalGroup(name, int(dims[i]), z[f"group_{i}"]) for i, name in enumerate(names)}
    points, tets = z["points"], z["tets"]
    if points.ndim != 2 or points.shape[1] != 3 or tets.ndim != 2 or tets.shape[1] != 4:
        return None
    return TetMesh(points, tets, groups, str(z["source"]))


def load(path: Path, key: str) -> TetMesh | None:
    """The cached mesh at ``path``, or None if it is missing, unreadable, corrupt or another key's."""
    try:
        with np.load(path, allow_pickle=False) as z:
            return _from_arrays(z, key)
    except Exception:  # missing, unreadable, truncated, not a zip, a damaged member: a miss
        return None


def store(path: Path, mesh: TetMesh, key: str) -> bool:
    """Write ``mesh`` to ``path`` atomically; False (and nothing left behind) if it cannot."""
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **_to_arrays(mesh, key))
        os.replace(tmp, path)
        return True
    except Exception:  # read-only or full disk, no permission, ...: caching is only an optimisation
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        return False


def cached_mesh(generator: str, function: str, kwargs: dict, build: Callable[[], TetMesh]) -> TetMesh:
    """The mesh ``build()`` returns for ``generator`` called as ``function(**kwargs)``: from the
    cache when it holds it, else built and stored (when the cache is on and writable)."""
    folder = cache_dir()
    key = cache_key(generator, function, kwargs) if folder is not None else None
    if key is None:
        return build()
    path = cache_path(folder, generator, key)
    mesh = load(path, key)
    if mesh is not None:
        return mesh
    mesh = build()
    store(path, mesh, key)
    return mesh


__all__ = ["CACHE_FORMAT", "cache_dir", "cache_key", "cache_path", "cached_mesh", "load", "store"]
