"""The generated-mesh cache (gdem_fracture.mesh.cache, used by model_builder.build_mesh).

Every test points $GDEM_CACHE_DIR at its own tmp folder: nothing here touches the user's home.
"""
from __future__ import annotations

import os
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import meshio
import numpy as np
import pytest

import gdem_fracture.mesh.beams as beams
import gdem_fracture.mesh.rod as rod
from gdem_fracture.mesh import cache
from gdem_fracture.mesh.box import structured_box
from gdem_fracture.model_builder import build_mesh
from gdem_fracture.scene import MeshSpec

ROD = MeshSpec(generator="rod", length=0.1, diameter=0.02, element_size=0.01, optimize=False)
DCB = MeshSpec(generator="dcb", builder_args=dict(length=0.01, crack_length=0.004, width=0.002, element_size=0.001))


def _scene(spec: MeshSpec):
    return SimpleNamespace(mesh=spec)  # build_mesh reads only the scenario's [mesh]


def _files(folder: Path) -> list[Path]:
    return sorted(folder.glob("*")) if folder.is_dir() else []


def _assert_identical(a, b):
    """Bitwise the same TetMesh: arrays (dtype, shape, bytes), groups in order, source."""
    for x, y in ((a.points, b.points), (a.tets, b.tets)):
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
    assert list(a.groups) == list(b.groups)
    for name, g in a.groups.items():
        h = b.groups[name]
        assert (g.name, g.dim) == (h.name, h.dim)
        assert g.entities.dtype == h.entities.dtype and g.entities.shape == h.entities.shape
        assert g.entities.tobytes() == h.entities.tobytes()
    assert a.source == b.source


@pytest.fixture
def folder(tmp_path, monkeypatch):
    d = tmp_path / "meshes"
    monkeypatch.setenv("GDEM_CACHE_DIR", str(d))
    return d


@pytest.fixture
def counted(monkeypatch):
    """Count the calls of the rod and dcb builders (still building for real)."""
    calls = {"build_rod": 0, "build_dcb": 0}

    def count(module, name):
        real = getattr(module, name)

        def builder(**kw):
            calls[name] += 1
            return real(**kw)
        monkeypatch.setattr(module, name, builder)
    count(rod, "build_rod")
    count(beams, "build_dcb")
    return calls


def _no_gmsh(monkeypatch):
    """From here on any builder or gmsh call fails the test."""
    def boom(*a, **k):
        raise AssertionError("meshed again: the cache was not used")
    import gmsh

    monkeypatch.setattr(rod, "build_rod", boom)
    monkeypatch.setattr(beams, "build_dcb", boom)
    monkeypatch.setattr(gmsh, "initialize", boom)


@pytest.mark.parametrize("spec", [ROD, DCB], ids=["rod", "dcb"])
def test_a_hit_is_bitwise_the_fresh_mesh_and_does_not_mesh(folder, monkeypatch, spec):
    first = build_mesh(_scene(spec))
    assert len(_files(folder)) == 1 and _files(folder)[0].suffix == ".npz"
    monkeypatch.setenv("GDEM_CACHE_DIR", "off")
    fresh = build_mesh(_scene(spec))  # no cache at all
    _assert_identical(first, fresh)
    monkeypatch.setenv("GDEM_CACHE_DIR", str(folder))
    _no_gmsh(monkeypatch)
    again = build_mesh(_scene(spec))
    _assert_identical(again, fresh)
    assert again.groups and all(g.entities.size for g in again.groups.values() if g.dim == 3)


def test_a_changed_parameter_misses(folder, counted):
    build_mesh(_scene(ROD))
    build_mesh(_scene(ROD))
    assert counted["build_rod"] == 1
    coarser = build_mesh(_scene(replace(ROD, element_size=0.012)))
    assert counted["build_rod"] == 2 and len(_files(folder)) == 2
    build_mesh(_scene(replace(ROD, optimize=True)))
    assert counted["build_rod"] == 3 and len(_files(folder)) == 3
    build_mesh(_scene(replace(ROD, sort_axis="x")))  # ordering only: the same mesh
    assert counted["build_rod"] == 3
    build_mesh(_scene(DCB))
    build_mesh(_scene(MeshSpec(generator="dcb", builder_args={**DCB.builder_args, "crack_length": 0.005})))
    assert counted["build_dcb"] == 2 and len(_files(folder)) == 5
    assert coarser.n_tets < build_mesh(_scene(ROD)).n_tets


def test_the_key_covers_versions_and_format(monkeypatch):
    kw = dict(length=0.1, diameter=0.02)
    base = cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", kw)
    assert len(base) == 64 and base == cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", dict(kw))
    assert base != cache.cache_key("dcb", "gdem_fracture.mesh.rod.build_rod", kw)
    assert base != cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", {**kw, "length": 0.1 + 1e-12})
    monkeypatch.setattr(cache, "_gmsh_version", lambda: "0.0.1")
    assert cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", kw) != base
    monkeypatch.undo()
    monkeypatch.setattr(cache, "CACHE_FORMAT", cache.CACHE_FORMAT + 1)
    assert cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", kw) != base
    monkeypatch.undo()
    import gdem_fracture

    monkeypatch.setattr(gdem_fracture, "__version__", "99.0")
    assert cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", kw) != base
    monkeypatch.undo()
    assert cache.cache_key("rod", "gdem_fracture.mesh.rod.build_rod", kw) == base
    assert cache.cache_key("rod", "f", {"length": float("nan")}) is None  # not cached
    assert cache.cache_key("rod", "f", {"path": object()}) is None
    assert cache.cache_key("rod", "f", {"n": np.int64(3)}) == cache.cache_key("rod", "f", {"n": 3})


@pytest.mark.parametrize("damage", ["garbage", "truncated", "empty", "other key", "folder"])
def test_a_corrupt_file_is_rebuilt_and_rewritten(folder, counted, damage):
    first = build_mesh(_scene(ROD))
    [path] = _files(folder)
    good = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    elif damage == "truncated":
        path.write_bytes(good[: len(good) // 2])
    elif damage == "empty":
        path.write_bytes(b"")
    elif damage == "other key":  # a valid cache file of another mesh under this name
        other = structured_box((2, 2, 2), (0.01, 0.01, 0.01))
        assert cache.store(path, other, "0" * 64)
    else:  # something that cannot be read as a file at all
        path.unlink()
        path.mkdir()
    again = build_mesh(_scene(ROD))
    assert counted["build_rod"] == 2
    _assert_identical(again, first)
    if damage == "folder":  # cannot be replaced by a file: still no error, just not cached
        assert path.is_dir()
        return
    assert path.read_bytes() != b"" and cache.load(path, path.stem.split("-", 1)[1]) is not None
    build_mesh(_scene(ROD))
    assert counted["build_rod"] == 2  # the rewritten file is used
    assert [p.name for p in _files(folder)] == [path.name]  # no temporary file left behind


@pytest.mark.parametrize("value", ["off", "none", "OFF", " None "])
def test_a_disabled_cache_builds_every_time_and_writes_nothing(tmp_path, monkeypatch, counted, value):
    monkeypatch.setenv("GDEM_CACHE_DIR", value)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() is None
    a = build_mesh(_scene(ROD))
    b = build_mesh(_scene(ROD))
    assert counted["build_rod"] == 2
    _assert_identical(a, b)
    assert not any(tmp_path.rglob("*"))


def test_the_cache_folder_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("GDEM_CACHE_DIR", str(tmp_path / "mine"))
    assert cache.cache_dir() == tmp_path / "mine"
    monkeypatch.delenv("GDEM_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "gdem-fracture" / "meshes"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() == tmp_path / "home" / ".cache" / "gdem-fracture" / "meshes"


def test_an_unwritable_cache_folder_only_disables_caching(tmp_path, monkeypatch, counted):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    monkeypatch.setenv("GDEM_CACHE_DIR", str(blocker / "meshes"))  # cannot be created, even by root
    a = build_mesh(_scene(ROD))
    b = build_mesh(_scene(ROD))
    assert counted["build_rod"] == 2
    _assert_identical(a, b)
    if os.name == "posix" and os.geteuid() != 0:  # a read-only folder (root writes anyway)
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            monkeypatch.setenv("GDEM_CACHE_DIR", str(ro))
            build_mesh(_scene(ROD))
            assert counted["build_rod"] == 3 and not any(ro.iterdir())
        finally:
            ro.chmod(0o700)


def test_a_failed_write_leaves_nothing_behind(folder, monkeypatch, counted):
    def full_disk(*a, **k):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(cache.os, "replace", full_disk)
    build_mesh(_scene(ROD))
    assert counted["build_rod"] == 1 and _files(folder) == []


def test_a_mesh_file_is_not_cached(folder, tmp_path):
    box = structured_box((2, 2, 4), (0.01, 0.01, 0.02))
    meshio.write(str(tmp_path / "block.vtu"), meshio.Mesh(box.points, [("tetra", box.tets)]))
    m = build_mesh(_scene(MeshSpec(generator="file", file=tmp_path / "block.vtu")))
    assert m.n_tets == box.n_tets and _files(folder) == []
