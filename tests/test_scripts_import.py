"""Every shipped script imports on the environment ``make setup`` builds from pyproject.toml,
every third-party module dlc imports is declared there, and the notebooks stay paired with
their jupytext percent scripts (committed without outputs).

The CI builds a fresh ``.venv`` from pyproject.toml (``make setup``), so under ``make test``
the import test is the "runs on a clean environment" check; the declaration test also covers
imports that only run inside functions (lazy ones), which importing a script does not reach.
"""

from __future__ import annotations

import ast
import importlib.metadata
import importlib.util
import re
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: pytest brings tomli
    import tomli as tomllib

REPO = Path(__file__).resolve().parents[1]
SCRIPTS = [*sorted((REPO / "scripts").glob("*.py")), REPO / "train.py"]
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.ipynb"))


def rel(path: Path) -> str:
    """``path`` relative to the checkout (its name when outside it)."""
    return str(path.relative_to(REPO)) if path.is_relative_to(REPO) else path.name


@pytest.mark.parametrize("path", SCRIPTS, ids=rel)
def test_script_imports(path: Path):
    """Import the script as a module (``__name__`` is not ``__main__``, so nothing runs)."""
    spec = importlib.util.spec_from_file_location(f"_shipped_script_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ModuleNotFoundError as err:
        pytest.fail(
            f"{rel(path)} needs module {err.name!r}, which is not installed: add its "
            f"distribution to pyproject.toml's dependencies ({err})"
        )


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement string (PEP 503)."""
    name = re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", requirement.strip()).group(0)
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared() -> tuple[set[str], set[str]]:
    """(runtime, development) distribution names: ``dependencies`` plus the optional extras
    but ``dev`` (installed on demand, e.g. ``[slurm]``), and the ``dev`` extra."""
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    extras = project.get("optional-dependencies", {})
    runtime = {_name(r) for r in project["dependencies"]}
    runtime |= {_name(r) for key, reqs in extras.items() if key != "dev" for r in reqs}
    return runtime, {_name(r) for r in extras.get("dev", [])}


def _third_party_imports(path: Path, script: bool) -> set[str]:
    """Top-level names of the absolute imports in ``path`` (module level or inside
    functions) that are neither the standard library nor ``dlc``; for a ``script`` (run with
    its folder on ``sys.path``) not the modules beside it either."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    local = {p.stem for p in path.parent.iterdir()} if script else set()
    return {n for n in names if n not in sys.stdlib_module_names | local and n != "dlc"}


def _undeclared(files: list[Path], declared: set[str], script: bool) -> list[str]:
    distributions = importlib.metadata.packages_distributions()
    problems = []
    for path in files:
        for name in sorted(_third_party_imports(path, script)):
            dists = distributions.get(name)
            if not dists:
                problems.append(f"{rel(path)}: imports {name!r}, which no installed package has")
            elif not {_name(d) for d in dists} & declared:
                problems.append(f"{rel(path)}: imports {name!r} from {', '.join(sorted(dists))}, "
                                "which pyproject.toml does not declare")  # fmt: skip
    return problems


def test_every_third_party_import_is_declared():
    """dlc/, scripts/ and train.py against the runtime dependencies; the notebooks' percent
    scripts may also use the dev extra (jupytext and nbmake run them)."""
    runtime, dev = _declared()
    problems = _undeclared(sorted((REPO / "dlc").rglob("*.py")), runtime, script=False)
    problems += _undeclared(SCRIPTS, runtime, script=True)
    problems += _undeclared(sorted((REPO / "notebooks").glob("*.py")), runtime | dev, script=True)
    assert not problems, "\n".join(problems)


def test_the_declaration_check_names_what_is_missing(tmp_path):
    """A package installed only as another's dependency (apsw comes with rosbags) is
    undeclared until listed; a module no package provides is named as such; the standard
    library, dlc and a module beside a script are not third-party."""
    probe = tmp_path / "probe.py"
    (tmp_path / "helper.py").write_text("")
    probe.write_text(
        "import os\nimport numpy as np\nimport helper\nfrom dlc.io import labels\n"
        "def lazy():\n    import apsw\n    from not_a_module_anywhere import x\n"
    )
    runtime, _ = _declared()
    assert _undeclared([probe], runtime - {"apsw"}, script=True) == [
        "probe.py: imports 'apsw' from apsw, which pyproject.toml does not declare",
        "probe.py: imports 'not_a_module_anywhere', which no installed package has",
    ]
    assert "helper" in _third_party_imports(probe, script=False)


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=rel)
def test_notebook_is_paired_and_has_no_outputs(notebook: Path):
    """``jupytext --to py:percent`` of the notebook gives the committed script's cells, and
    the notebook is committed without outputs (``jupytext --to ipynb --update X.py``
    regenerates it)."""
    import jupytext

    script = notebook.with_suffix(".py")
    assert script.is_file(), f"{rel(notebook)} has no paired {rel(script)}"
    nb = jupytext.read(notebook)
    paired = jupytext.read(script)
    assert nb.metadata["jupytext"]["formats"] == "ipynb,py:percent"
    cells = [(c.cell_type, c.source) for c in nb.cells]
    assert cells == [(c.cell_type, c.source) for c in paired.cells], (
        f"{rel(notebook)} and {rel(script)} differ: run jupytext --sync {rel(script)}"
    )
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(not c.outputs and c.execution_count is None for c in code), (
        f"{rel(notebook)} has outputs: commit it cleared"
    )


def test_every_notebook_script_has_its_notebook():
    scripts = {p.stem for p in (REPO / "notebooks").glob("*.py")}
    assert scripts and scripts == {p.stem for p in NOTEBOOKS}
