"""An FMU's ``requirements.txt``: the distributions its own code imports, pinned.

The FMU script's imports are followed through every ``rpo`` module (and the
user's modules bundled beside it) it reaches, statically, with ``ast``:
imports inside functions and ``try`` blocks count, since the FMU runs them
(the estimator's embree ray caster among them). The third-party top-level
names found are mapped to their installed distributions and pinned to the
versions this build runs with (``importlib.metadata``), so the FMU is
deployed (``pythonfmu deploy``) with the libraries it was built and tested
against, and only those: the dynamics and the controller need numpy and
scipy, not the renderer's numba, opencv, trimesh and embreex.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from importlib import metadata
from pathlib import Path
from typing import Iterable, Sequence

from rpo.errors import RpoError

# imports the static walk cannot see: a third-party module that imports another
# distribution only inside its own functions (trimesh's embree backend)
IMPLIED = {"trimesh.ray.ray_pyembree": ("embreex",)}


class RequirementError(RpoError, RuntimeError):
    """An FMU imports a module that is neither stdlib, bundled nor installed."""


def requirements(script: Path, extra_files: Sequence[Path] = ()) -> list[str]:
    """Pinned requirements (``name==version``) of the FMU built from ``script``.

    Parameters
    ----------
    script : Path
        The FMU script (``rpo_<block>_fmu.py``).
    extra_files : sequence of Path
        Modules or folders bundled beside it (their imports are followed).

    Returns
    -------
    list of str
        Sorted, one distribution per line of ``requirements.txt``.

    Raises
    ------
    RequirementError
        An imported top-level module is not installed in this environment.
    """
    local = {Path(f).stem: Path(f) for f in extra_files}
    modules = imported_modules(Path(script), local)
    dists = metadata.packages_distributions()
    names, problems = set(), []
    for module in modules:
        top = module.split(".")[0]
        if top in local or top == "rpo" or top in sys.stdlib_module_names or top == "__future__":
            continue
        if top not in dists:
            problems.append(top)
            continue
        names.update(dists[top][:1])
        names.update(IMPLIED.get(module, ()))
    if problems:
        raise RequirementError(f"{Path(script).name} imports modules that are not installed: {sorted(problems)}")
    return sorted(f"{metadata.distribution(n).metadata['Name']}=={metadata.version(n)}" for n in names)


def imported_modules(script: Path, local: dict[str, Path] | None = None) -> set[str]:
    """Every module name imported by ``script`` and the project modules it reaches.

    Parameters
    ----------
    script : Path
        A Python file.
    local : dict of str to Path, optional
        Top-level names of bundled user modules (followed like ``rpo``).
    """
    local = local or {}
    seen_files: set[Path] = set()
    found: set[str] = set()
    todo = [script.resolve()]
    while todo:
        path = todo.pop()
        if path in seen_files:
            continue
        seen_files.add(path)
        for name in _imports(path):
            found.add(name)
            if name.split(".")[0] in ("rpo", *local):
                todo.extend(_project_files(name, local))
    return found


def _imports(path: Path) -> Iterable[str]:
    """Absolute names of the modules a file imports (``from a import b``: ``a`` and ``a.b``)."""
    tree = ast.parse(path.read_text(), str(path))
    package = _package_of(path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against the file's package
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(p for p in [*parts, base] if p)
            yield base
            # ``from rpo.blocks import ports`` may name a submodule
            yield from (f"{base}.{a.name}" for a in node.names if a.name != "*")


def _package_of(path: Path) -> str:
    """Dotted package of ``path`` by its ``__init__.py`` parents (``""`` for a loose script)."""
    parts, folder = [], path.parent
    while (folder / "__init__.py").is_file():
        parts.insert(0, folder.name)
        folder = folder.parent
    return ".".join(parts)


def _project_files(name: str, local: dict[str, Path]) -> list[Path]:
    """Source files run by importing ``name``: each package ``__init__`` on the way, the module."""
    top = name.split(".")[0]
    files = []
    for i in range(1, name.count(".") + 2):
        dotted = ".".join(name.split(".")[:i])
        if top in local and i == 1:
            origin = local[top]
            origin = origin / "__init__.py" if origin.is_dir() else origin
        else:
            try:
                spec = importlib.util.find_spec(dotted)
            except (ImportError, ValueError):
                spec = None
            origin = Path(spec.origin) if spec is not None and spec.origin else None
        if origin is None or origin.suffix != ".py" or not origin.is_file():
            break  # a name imported from a module (a class), not a submodule
        files.append(origin.resolve())
    return files
