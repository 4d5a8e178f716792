"""Shared test set-up."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="session", autouse=True)
def _mesh_cache_in_a_session_tmp_dir(tmp_path_factory):
    """Generated meshes are cached (gdem_fracture.mesh.cache) in a folder of this test session,
    never in the user's ~/.cache; subprocesses (the CLI tests) inherit it. A test of the cache
    itself sets its own folder with monkeypatch.setenv."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GDEM_CACHE_DIR", str(tmp_path_factory.mktemp("gdem_mesh_cache")))
        yield
