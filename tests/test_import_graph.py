"""The package's import graph (issue 13).

* ``constitutive/`` (the laws) imports nothing from ``gdem_fracture``: a law file can be tested
  and reused on its own; it raises its own ``constitutive.errors.LawError``.
* Engine modules import nothing from ``gdem_fracture/scenario/`` (the TOML loader): only the
  front-ends listed in :data:`SCENARIO_FRONT_ENDS` turn a file into the engine's value types.

Imports are read with ``ast`` (module level and inside functions, absolute and relative, and
``importlib.import_module("...")`` with a literal name), so a lazy import counts too.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENGINE = ROOT / "gdem_fracture"
LAWS = ROOT / "constitutive"

# The front-ends: the only modules of gdem_fracture/ allowed to import gdem_fracture.scenario
# (the TOML loader). Paths relative to gdem_fracture/; a trailing "/" means a whole package.
# Everything else is engine and takes the engine's value types (gdem_fracture.scene), never a
# scenario file. Adding a module here is a design decision: say why in its entry.
SCENARIO_FRONT_ENDS = (
    "cli.py",              # the gdem command
    "api.py",              # the public Python API: Simulation.from_toml
    "run.py",              # run_scenario: a scenario file (or a parsed Scenario) to results
    "error_catalogue.py",  # the bad-input catalogue quotes the loader's own wording
    "fracture_report.py",  # the fracture report runs scenario files
    "advisor.py",          # gdem advise SCENARIO.toml
    "resume_policy.py",    # gdem run --resume DIR --set ...: compares and overrides scenario documents
    "study/",              # gdem study: runs the study's scenario files
    "report/",             # reports made from scenario files
    "scenario/",           # the loader itself
)


def _imports(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """(line, absolute dotted name) of every import in ``path`` (a file under ``root``), including
    the names imported by ``from X import a, b`` as ``X.a``, ``X.b`` (so ``from gdem_fracture
    import scenario`` counts); relative imports are resolved against the file's package."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = list(path.relative_to(root).parts[:-1])  # the package of a module and of an __init__.py
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.append((node.lineno, module))
            found += [(node.lineno, f"{module}.{a.name}") for a in node.names if a.name != "*"]
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else ""
            if name in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant) \
                    and isinstance(node.args[0].value, str):
                found.append((node.lineno, node.args[0].value))
    return found


def _is(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


def _first_per_line(imports: list[tuple[int, str]], package: str) -> list[tuple[int, str]]:
    """The imports of ``package`` (or below it), one per source line."""
    hits = {}
    for line, name in imports:
        if _is(name, package):
            hits.setdefault(line, name)
    return sorted(hits.items())


def _law_files() -> list[Path]:
    files = sorted(LAWS.rglob("*.py"))
    assert len(files) > 10 and LAWS / "templates" / "user_law_template.py" in files
    return files


def _offending_law_imports() -> list[str]:
    return [f"{p.relative_to(ROOT)}:{line}: imports {name}"
            for p in _law_files() for line, name in _first_per_line(_imports(p), "gdem_fracture")]


def _is_front_end(path: Path) -> bool:
    rel = path.relative_to(ENGINE).as_posix()
    return any(rel.startswith(f) if f.endswith("/") else rel == f for f in SCENARIO_FRONT_ENDS)


def _offending_scenario_imports() -> list[str]:
    files = sorted(ENGINE.rglob("*.py"))
    assert len(files) > 20
    return [f"{p.relative_to(ROOT)}:{line}: imports {name}"
            for p in files if not _is_front_end(p)
            for line, name in _first_per_line(_imports(p), "gdem_fracture.scenario")]


def test_the_laws_import_nothing_from_the_engine():
    found = _offending_law_imports()
    assert not found, "constitutive/ must not import gdem_fracture (use constitutive.errors.LawError):\n" + \
        "\n".join(found)


def test_importing_the_laws_loads_no_engine_module():
    modules = sorted(p.relative_to(ROOT).with_suffix("").as_posix().replace("/", ".")
                     for p in LAWS.glob("*.py") if p.name != "__init__.py")
    code = ("import sys, constitutive\n"
            + "".join(f"import {m}\n" for m in modules)
            + "engine = sorted(m for m in sys.modules if m.startswith('gdem_fracture'))\n"
            "assert not engine, engine\n"
            "law = constitutive.load_user_law('constitutive/templates/user_law_template.py')\n"
            "assert law.name == 'user_bilinear'\n"
            "try:\n"
            "    constitutive.get_law('nope')\n"
            "except constitutive.LawError as e:\n"
            "    assert e.exit_code == 2 and e.fix\n"
            "engine = sorted(m for m in sys.modules if m.startswith('gdem_fracture'))\n"
            "assert not engine, engine\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_engine_modules_do_not_import_the_scenario_loader():
    found = _offending_scenario_imports()
    assert not found, ("engine modules must not import gdem_fracture.scenario (take gdem_fracture.scene types; "
                       "only the front-ends in SCENARIO_FRONT_ENDS may):\n" + "\n".join(found))


def test_the_front_ends_exist_and_the_scan_sees_their_imports():
    # the list names real modules
    for f in SCENARIO_FRONT_ENDS:
        assert (ENGINE / f).exists(), f
    # the CLI reaches the loader through the API (Simulation.from_toml): the scan sees it there
    assert any(_is(n, "gdem_fracture.scenario") for _, n in _imports(ENGINE / "api.py"))


def test_the_scan_finds_what_it_looks_for(tmp_path):
    """Every import form the scans must catch, in a probe under a fake package tree."""
    fake = tmp_path / "gdem_fracture"
    (fake / "loads").mkdir(parents=True)
    probe = fake / "loads" / "probe.py"
    probe.write_text("import gdem_fracture.scenario.loader\n"
                     "from gdem_fracture import scenario\n"
                     "from ..scenario import load_scenario\n"
                     "def f():\n    from gdem_fracture.scenario.loader import show\n"
                     "import importlib\nimportlib.import_module('gdem_fracture.scenario')\n"
                     "from gdem_fracture import scene, mesh\nimport gdem_fracture.scene\n")
    hits = _first_per_line(_imports(probe, tmp_path), "gdem_fracture.scenario")
    assert [line for line, _ in hits] == [1, 2, 3, 5, 7], hits  # not lines 8-9 (gdem_fracture.scene)
    assert hits[2] == (3, "gdem_fracture.scenario")  # the relative import, resolved
    assert not _is("gdem_fracture.scene", "gdem_fracture.scenario")
    assert not _is_front_end(ENGINE / "loads" / "nodal.py") and _is_front_end(ENGINE / "study" / "runs.py")
    laws = tmp_path / "constitutive"
    laws.mkdir()
    (laws / "bad.py").write_text("def check(p):\n    from gdem_fracture.errors import InputError\n")
    assert _first_per_line(_imports(laws / "bad.py", tmp_path), "gdem_fracture") == [(2, "gdem_fracture.errors")]
