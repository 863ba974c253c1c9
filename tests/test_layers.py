"""The import layers and the package list, as the installed wheel sees them.

``pyproject.toml`` maps the repository's fixed folders into one package,
``rpo`` (``systems/_root`` is ``rpo``, ``blocks/`` is ``rpo.blocks`` ...).
An editable install resolves those names with an import hook, which grimp
(import-linter's graph builder) cannot walk, so :func:`staged_rpo` lays out
the wheel's tree as symlinks, one per module of each listed package, and the
contracts are checked on it. Only listed packages are staged: a forgotten
one would be missing from the graph, hence :func:`test_every_package_is_listed`.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SETUPTOOLS = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
LINT_IMPORTS = Path(sys.executable).parent / "lint-imports"


def package_folder(package: str) -> Path:
    """The folder of ``package`` under the ``package-dir`` mapping (longest prefix wins)."""
    mapping = SETUPTOOLS["package-dir"]
    base = max((k for k in mapping if package == k or package.startswith(k + ".")), key=len, default=None)
    if base is None:
        raise LookupError(f"package {package!r}: no package-dir entry maps it")
    rest = package[len(base):].lstrip(".")
    return REPO / mapping[base] / Path(*rest.split(".")) if rest else REPO / mapping[base]


@pytest.fixture(scope="module")
def staged_rpo(tmp_path_factory) -> Path:
    """A folder holding ``rpo/`` laid out as in the wheel, modules symlinked to the checkout."""
    root = tmp_path_factory.mktemp("staged")
    for package in SETUPTOOLS["packages"]:
        dest = root / Path(*package.split("."))
        dest.mkdir(parents=True, exist_ok=True)
        for module in package_folder(package).glob("*.py"):
            (dest / module.name).symlink_to(module)
    return root


def test_every_package_is_listed():
    """Each folder with an ``__init__.py`` under the mapped folders is in ``packages``."""
    listed = set(SETUPTOOLS["packages"])
    folders = {package_folder(p).resolve(): p for p in listed}
    missing = []
    for top in ("blocks", "renderer", "fmus", "systems"):
        for init in sorted((REPO / top).rglob("__init__.py")):
            folder = init.parent.resolve()
            if "__pycache__" not in folder.parts and folder not in folders:
                missing.append(str(folder.relative_to(REPO)))
    assert not missing, f"folders with __init__.py missing from pyproject's packages: {missing}"


def test_import_contracts_hold(staged_rpo):
    """``lint-imports`` keeps every contract of ``pyproject.toml`` (layers, master without blocks)."""
    assert LINT_IMPORTS.is_file(), f"{LINT_IMPORTS}: not installed; pip install -e '.[dev]' (import-linter)"
    env = {**os.environ, "PYTHONPATH": str(staged_rpo)}
    run = subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-2000:]
    # the staged tree, not the editable hook, was analysed: the whole package was seen
    n_files = sum(1 for _ in staged_rpo.rglob("*.py"))
    assert f"Analyzed {n_files} files" in run.stdout, run.stdout[-2000:]


def import_cycles(graph) -> list[list[str]]:
    """Strongly connected groups of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(module: str) -> None:
        index[module] = low[module] = len(index)
        stack.append(module)
        for imported in graph.find_modules_directly_imported_by(module):
            if imported not in index:
                visit(imported)
                low[module] = min(low[module], low[imported])
            elif imported in stack:
                low[module] = min(low[module], index[imported])
        if low[module] == index[module]:
            group = []
            while not group or group[-1] != module:
                group.append(stack.pop())
            if len(group) > 1:
                cycles.append(sorted(group))

    for module in sorted(graph.modules):
        if module not in index:
            visit(module)
    return cycles


def test_no_import_cycle(staged_rpo):
    """No module reaches itself through imports, those inside functions included."""
    import grimp  # installed with import-linter

    # grimp locates "rpo" with find_spec, which answers from sys.modules first
    # (the editable checkout): hide the imported rpo while it looks, then put it back
    saved = {k: sys.modules.pop(k) for k in list(sys.modules) if k == "rpo" or k.startswith("rpo.")}
    sys.path.insert(0, str(staged_rpo))
    try:
        graph = grimp.build_graph("rpo", cache_dir=None)
    finally:
        sys.path.remove(str(staged_rpo))
        sys.modules.update(saved)
    assert "rpo.systems.reports.registry" in graph.modules, sorted(graph.modules)[:20]
    assert import_cycles(graph) == []


class FakeGraph:
    """The two grimp calls :func:`import_cycles` makes, over a dict of imports."""

    def __init__(self, imports: dict[str, set[str]]) -> None:
        self.imports = imports
        self.modules = set(imports) | {m for targets in imports.values() for m in targets}

    def find_modules_directly_imported_by(self, module: str) -> set[str]:
        return self.imports.get(module, set())


def test_import_cycles_finds_a_circle_through_three_modules():
    graph = FakeGraph({"a": {"b"}, "b": {"c", "d"}, "c": {"a"}, "d": set(), "e": {"a"}})
    assert import_cycles(graph) == [["a", "b", "c"]]
    assert import_cycles(FakeGraph({"a": {"b"}, "b": {"c"}, "e": {"a"}})) == []
