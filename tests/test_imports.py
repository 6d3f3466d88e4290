"""The package's import graph has no circle: between its subpackages (and top-level modules),
and between its modules.

Every ``import`` of an ``sdp_torchrl`` module counts, the ones inside functions too: a lazy
import is still a dependency, and the circle this test was written for (``utils`` imported
``training`` inside ``plot_curve``; ``training`` imports ``utils``) hid in one.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "sdp_torchrl"


def modules(src: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``src``, by dotted name (a package by its own name)."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imported_modules(name: str, path: Path, known: dict[str, Path], package: str) -> set[str]:
    """The modules of ``package`` that module ``name`` imports, anywhere in its file: for
    ``from a.b import c``, ``a.b.c`` where that is a module, else ``a.b``."""
    is_package = path.name == "__init__.py"
    here = name.split(".") if is_package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package `level - 1` levels above this one
                base = ".".join([*here[:len(here) - node.level + 1], *filter(None, [base])])
            targets = [f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base
                       for alias in node.names]
        else:
            continue
        for target in targets:
            if target != package and not target.startswith(package + "."):
                continue
            while target not in known:  # `import a.b.C`-like names: their module
                target = target.rpartition(".")[0]
            if target != name:
                found.add(target)
    return found


def unit(module: str) -> str:
    """The subpackage or top-level module a module belongs to; the root package is its own."""
    parts = module.split(".")
    return ".".join(parts[:2])


def import_graph(src: Path, package: str, *, by_unit: bool) -> dict[str, dict[str, str]]:
    """``{importer: {imported: the module whose import makes the edge}}``, between modules or,
    with ``by_unit``, between subpackages and top-level modules."""
    known = modules(src, package)
    graph: dict[str, dict[str, str]] = {}
    for name, path in known.items():
        for target in imported_modules(name, path, known, package):
            a, b = (unit(name), unit(target)) if by_unit else (name, target)
            if a != b:
                graph.setdefault(a, {}).setdefault(b, name)
    return graph


def find_cycle(graph: dict[str, dict[str, str]]) -> list[str] | None:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or None (a depth-first search)."""
    state: dict[str, str] = {}  # "open" while on the path, "done" once explored
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = "open"
        path.append(node)
        for nxt in sorted(graph.get(node, {})):
            if state.get(nxt) == "open":
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        path.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def _explain(graph: dict[str, dict[str, str]], cycle: list[str]) -> str:
    return " -> ".join(cycle) + "; the imports: " + ", ".join(
        f"{graph[a][b]} imports {b}" for a, b in zip(cycle, cycle[1:], strict=False))


@pytest.mark.parametrize("by_unit", [True, False], ids=["subpackages", "modules"])
def test_the_package_has_no_import_circle(by_unit):
    graph = import_graph(SRC, PACKAGE, by_unit=by_unit)
    assert graph, "no imports found: is SRC right?"
    cycle = find_cycle(graph)
    assert cycle is None, _explain(graph, cycle)


def test_the_layers_read_bottom_up():
    # The ground floor imports nothing of the package; analysis and the recipes sit on top.
    graph = import_graph(SRC, PACKAGE, by_unit=True)
    assert not graph.get("sdp_torchrl.utils")
    assert "sdp_torchrl.training" in graph["sdp_torchrl.analysis"]
    below = {"sdp_torchrl.agents", "sdp_torchrl.training", "sdp_torchrl.data", "sdp_torchrl.envs"}
    for low in below:
        assert not set(graph.get(low, {})) & {"sdp_torchrl.analysis", "sdp_torchrl.recipes"}


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_a_circle_through_a_lazy_import_is_found(tmp_path):
    src = _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/low/__init__.py": "from pkg.low._a import f\n",
        "pkg/low/_a.py": "def f():\n    from pkg.high import g\n    return g\n",
        "pkg/high.py": "from pkg.low import f\n\ndef g():\n    return f\n",
        "pkg/other.py": "import os\nfrom . import high\n",
    })
    by_unit = import_graph(src, "pkg", by_unit=True)
    assert by_unit == {"pkg.low": {"pkg.high": "pkg.low._a"},
                       "pkg.high": {"pkg.low": "pkg.high"},
                       "pkg.other": {"pkg.high": "pkg.other"}}
    assert find_cycle(by_unit) == ["pkg.high", "pkg.low", "pkg.high"]
    assert find_cycle(import_graph(src, "pkg", by_unit=False)) == [
        "pkg.high", "pkg.low", "pkg.low._a", "pkg.high"]


def test_a_package_importing_its_own_init_is_a_module_circle(tmp_path):
    src = _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/sub/__init__.py": "from pkg.sub._a import f\n",
        "pkg/sub/_a.py": "from pkg.sub import _b\n\ndef f():\n    return _b\n",
        "pkg/sub/_b.py": "from pkg.sub import f\n",
    })
    assert find_cycle(import_graph(src, "pkg", by_unit=True)) is None
    assert find_cycle(import_graph(src, "pkg", by_unit=False)) == [
        "pkg.sub", "pkg.sub._a", "pkg.sub._b", "pkg.sub"]



# ------------------------------------------------------------------ private names
def private_reaches(src: Path, package: str) -> list[str]:
    """Imports of another subpackage's (or top-level module's) private names, as
    ``"<importer>:<line> imports <module>.<name>"``: a private module (``pkg.sub._x``) or
    a private name (``from pkg.sub import _f``). A package reads its own private modules;
    another reads what the package's ``__init__`` makes public."""
    found = []
    for name, path in modules(src, package).items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [(alias.name, "") for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join([*here[:len(here) - node.level + 1], *filter(None, [base])])
                targets = [(base, alias.name) for alias in node.names]
            else:
                continue
            for module, imported in targets:
                if not module.startswith(package + ".") or unit(module) == unit(name):
                    continue
                inner = module.split(".")[2:]
                if any(part.startswith("_") for part in [*inner, imported]):
                    found.append(f"{name}:{node.lineno} imports {module}"
                                 + (f".{imported}" if imported else ""))
    return found


def test_no_package_reaches_into_another_packages_private_names():
    assert private_reaches(SRC, PACKAGE) == []


def test_the_check_finds_a_private_reach(tmp_path):
    src = _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/low/__init__.py": "from pkg.low._a import f\n",
        "pkg/low/_a.py": "from pkg.low._b import g\n\ndef f():\n    return g\n",
        "pkg/low/_b.py": "def g():\n    pass\n",
        "pkg/high.py": ("from pkg.low import f\nfrom pkg.low._a import f\n"
                        "from pkg.low import _a\n\ndef h():\n    import pkg.low._b\n"),
    })
    assert private_reaches(src, "pkg") == [
        "pkg.high:2 imports pkg.low._a.f", "pkg.high:3 imports pkg.low._a",
        "pkg.high:6 imports pkg.low._b"]


# ------------------------------------------------------------------ scripts and the package
ROOT = SRC.parent
SCRIPT_FOLDERS = ("recipes", "benchmarks", "experiments", "examples")
BEING_EDITED: set[str] = set()  # scripts exempted while edited elsewhere (none now)


def path_edits_and_file_loads(path: Path) -> list[str]:
    """Where a file edits ``sys.path`` or loads a Python file by its path, as
    ``"<line>: <what>"``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        text = ast.unparse(node)
        if isinstance(node, ast.Attribute) and text.startswith("sys.path."):
            found.append((node.lineno, text))
        elif isinstance(node, (ast.Assign, ast.AugAssign)) and any(
                ast.unparse(t).startswith("sys.path") for t in
                (node.targets if isinstance(node, ast.Assign) else [node.target])):
            found.append((node.lineno, text))
        elif isinstance(node, ast.Attribute) and node.attr in (
                "spec_from_file_location", "run_path", "SourceFileLoader"):
            found.append((node.lineno, text))
    return [f"{line}: {text}" for line, text in sorted(found)]


def test_no_script_edits_the_import_path_or_loads_another_by_file():
    # The package is installed: scripts import it, and what one script shares with another
    # lives in the package. (Tests may load scripts by path.)
    offenders = {}
    for folder in (*SCRIPT_FOLDERS, "src"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            where = path_edits_and_file_loads(path)
            if where and str(path.relative_to(ROOT)) not in BEING_EDITED:
                offenders[str(path.relative_to(ROOT))] = where
    assert not offenders


def test_the_check_finds_path_edits_and_file_loads(tmp_path):
    script = tmp_path / "s.py"
    script.write_text("import sys, importlib.util, runpy\n"
                      "sys.path.insert(0, 'src')\n"
                      "sys.path[:] = [p for p in sys.path if p]\n"
                      "spec = importlib.util.spec_from_file_location('m', 'm.py')\n"
                      "runpy.run_path('x.py')\n"
                      "print(sys.argv)\n")
    assert [w.split(":")[0] for w in path_edits_and_file_loads(script)] == ["2", "3", "4", "5"]


def test_no_module_of_the_package_imports_a_script():
    scripts = {p.stem for folder in SCRIPT_FOLDERS for p in (ROOT / folder).glob("*.py")}
    for path in sorted((SRC / PACKAGE).rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                assert top not in {*SCRIPT_FOLDERS, "tests"}, f"{path} imports {name}"
                if top in scripts:  # e.g. `import metaworld`: the installed package, not ours
                    spec = importlib.util.find_spec(top)
                    origin = Path(spec.origin).parents if spec and spec.origin else []
                    assert spec is not None and not any(
                        ROOT / folder in origin for folder in SCRIPT_FOLDERS), \
                        f"{path} imports the script {name}"


def test_starting_a_recipe_imports_no_statistics_or_plotting_library():
    """scipy.stats and matplotlib load where a test or a plot runs: every recipe process (a
    study starts several) would otherwise pay their import at start-up."""
    import subprocess
    import sys

    code = ("import sys, sdp_torchrl.recipes; "
            "print(sorted(m for m in ('scipy.stats', 'matplotlib.pyplot') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
