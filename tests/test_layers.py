"""The layers import one way (docs/architecture.md): the core below robots, tools and tasks.

Every module under legged_lab/, assets/, tools/ and tasks/ is read with ``ast`` (module-level and
function-level imports, and ``importlib.import_module``/``__import__`` calls with a literal name),
and the rules are checked on what it imports:

- legged_lab imports none of tasks, tools, assets, experiments (they register into it);
- assets imports none of tasks, tools, experiments;
- tools import no tasks, assets or experiments;
- tasks use a tool only through its package (``tools.<pkg>``, what its ``__init__`` exports), never
  one of its modules (``tools.<pkg>.<module>``), and never import experiments;
- nothing under legged_lab, tasks or tools names a path under ``experiments`` (a string literal
  outside docstrings), so no installed code reads or writes there.

Each test lists every offender as ``file:line: what``.
"""

from __future__ import annotations

import ast
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = ("legged_lab", "assets", "tools", "tasks")
FORBIDDEN = {
    "legged_lab": ("tasks", "tools", "assets", "experiments"),
    "assets": ("tasks", "tools", "experiments"),
    "tools": ("tasks", "assets", "experiments"),
    "tasks": ("experiments",),
}
# A string literal that is a path under experiments/: "experiments", "experiments/x", ".../experiments/x".
_EXPERIMENTS_PATH = re.compile(r"(^|[/\\])experiments([/\\]|$)")


@dataclass(frozen=True)
class Import:
    line: int
    module: str
    """The dotted module imported (for ``from a.b import c``: ``a.b``, and ``a.b.c`` when c is a module)."""


def _files(layer: str) -> list[Path]:
    return sorted(p for p in (ROOT / layer).rglob("*.py") if "__pycache__" not in p.parts)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted: str) -> bool:
    path = ROOT.joinpath(*dotted.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


def imports_of(path: Path, tree: ast.AST | None = None) -> list[Import]:
    """What ``path`` imports, wherever in the file the import stands."""
    tree = tree or ast.parse(path.read_text(), str(path))
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [Import(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            found.append(Import(node.lineno, base))
            found += [Import(node.lineno, f"{base}.{a.name}") for a in node.names if _is_module(f"{base}.{a.name}")]
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("import_module", "__import__"):
                found.append(Import(node.lineno, node.args[0].value))
    return found


def _docstrings(tree: ast.AST) -> set[int]:
    """ids of the bare string statements (module, class, function and attribute docstrings)."""
    bodies = [node.body for node in ast.walk(tree) if isinstance(getattr(node, "body", None), list)]
    return {id(stmt.value) for body in bodies for stmt in body
            if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant) and isinstance(stmt.value.value, str)}


def experiments_paths_of(path: Path, tree: ast.AST | None = None) -> list[tuple[int, str]]:
    """String literals (outside docstrings) of ``path`` that name a path under experiments/."""
    tree = tree or ast.parse(path.read_text(), str(path))
    skip = _docstrings(tree)
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in skip
            and _EXPERIMENTS_PATH.search(node.value)]


def offenders(layer: str) -> list[str]:
    """``file:line: what`` for each broken rule in ``layer``."""
    out = []
    for path in _files(layer):
        rel = path.relative_to(ROOT)
        tree = ast.parse(path.read_text(), str(path))
        for imp in imports_of(path, tree):
            top, _, rest = imp.module.partition(".")
            if top in FORBIDDEN[layer]:
                out.append(f"{rel}:{imp.line}: imports {imp.module} ({layer} must not import {top})")
            elif layer == "tasks" and top == "tools" and rest.count(".") >= 1:
                out.append(f"{rel}:{imp.line}: imports {imp.module} (a tool's module; use its package "
                           f"tools.{rest.split('.')[0]})")
        if layer != "assets":
            out += [f"{rel}:{line}: names the path {text!r} under experiments/"
                    for line, text in experiments_paths_of(path, tree)]
    return sorted(set(out), key=lambda s: (s.split(":")[0], int(s.split(":")[1])))


@pytest.mark.parametrize("layer", LAYERS)
def test_layer_imports_only_below_itself(layer):
    found = offenders(layer)
    assert not found, f"{len(found)} offender(s) in {layer}/:\n" + "\n".join(found)


def test_the_checker_sees_every_kind_of_import(tmp_path, monkeypatch):
    pkg = tmp_path / "tasks" / "demo"
    (tmp_path / "tools" / "latent").mkdir(parents=True)
    (tmp_path / "tools" / "latent" / "__init__.py").write_text("")
    (tmp_path / "tools" / "latent" / "style.py").write_text("")
    pkg.mkdir(parents=True)
    (tmp_path / "tasks" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    source = pkg / "mod.py"
    source.write_text(
        '"""docstring that mentions experiments/x is fine"""\n'
        "import importlib\n"
        "from tools.latent import StyleModel\n"   # the package: allowed
        "from tools.latent import style\n"        # a module of it: not
        "def f():\n"
        "    import experiments.mimoc.train\n"
        "    importlib.import_module('tools.latent.style')\n"
        "    return 'experiments/mimoc/data.npz'\n"
        "from . import mod\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert sorted(i.module for i in imports_of(source)) == sorted([
        "importlib", "tools.latent", "tools.latent", "tools.latent.style", "experiments.mimoc.train",
        "tools.latent.style", "tasks.demo", "tasks.demo.mod"])
    found = offenders("tasks")
    assert [f.split(":")[1] for f in found] == ["4", "6", "7", "8"], found


# What importing every module of a layer may pull in, checked in a fresh interpreter: the static check
# above misses an import made by a dependency's entry point or by a module-level call.
_IMPORT_PROBE = """
import importlib, pkgutil, sys
layer, forbidden = sys.argv[1], sys.argv[2].split(",")
root = importlib.import_module(layer)
names = [m.name for m in pkgutil.walk_packages(root.__path__, layer + ".") if not m.name.endswith("__main__")]
for name in names:
    importlib.import_module(name)
loaded = sorted(m for m in sys.modules if m.split(".")[0] in forbidden)
print(len(names), *loaded)
"""


@pytest.mark.parametrize("layer", ["legged_lab", "tools"])
def test_importing_a_layer_loads_nothing_above_it(layer):
    import subprocess

    forbidden = [top for top in FORBIDDEN[layer] if top != "experiments"] + ["experiments"]
    proc = subprocess.run([sys.executable, "-c", _IMPORT_PROBE, layer, ",".join(forbidden)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    count, *loaded = proc.stdout.splitlines()[-1].split()
    assert int(count) > 10, f"only {count} modules of {layer} imported"
    assert not loaded, f"importing every module of {layer} loaded {loaded}"
