"""The layering rules of docs/architecture.md, checked on the parsed imports of every module.

- ``pneumact_common`` is the leaf: it imports nothing of pneumact, and every package may use it;
- ``fem`` and ``cfd_surrogate`` never import each other nor ``coupling``;
- no import cycle anywhere (module level and function level both count);
- inside ``coupling`` a module imports only from its own layer or the layers below it
  (:data:`COUPLING_LAYERS`, lowest first), and ``coupling.system`` imports nothing of pneumact
  but ``fem.curve``, ``cfd_surrogate`` and ``coupling.units``;
- function-local imports only for heavy optional libraries (:data:`HEAVY`), so that the import
  graph is visible at the top of each file;
- the light modules (result types, laws, tables) do not pull in gmsh or scikit-fem;
- the tests mirror the packages: every ``tests/**/test_<name>.py`` outside ``tests/integration/``
  tests the module or package ``<name>`` at the same path.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pneumact_common", "fem", "cfd_surrogate", "coupling")

#: The layers of ``coupling``, lowest first: a module may import its own layer and those below.
#: A prefix names a module or a whole subpackage. A new module of ``coupling`` goes here.
COUPLING_LAYERS: tuple[tuple[str, ...], ...] = (
    ("coupling.units", "coupling.reference"),  # leaves: the unit table and formatter; the paper's numbers
    ("coupling.system",),  # physics: laws, flow, TBC ODE, response metrics
    ("coupling.design", "coupling.options"),  # what is computed / how a run is carried out
    ("coupling.files",),  # file formats (reader + writer), cache, GCI store
    ("coupling.plots",),  # figures
    ("coupling.build",),  # Design -> stage objects (the only builder)
    ("coupling.stages",),  # the stages the commands compose: mesh, membrane, valve, response, closing, band
    ("coupling.paper",),  # scenarios, findings, summary.md
    ("coupling.commands._shared",),  # what every command shares: options, progress, report, exit codes
    ("coupling.commands.run",),  # `pneumact run`: the pipeline, run.json, its closing and band stages
    ("coupling.commands.converge",),  # `pneumact converge`
    ("coupling.commands.sweep",),  # `pneumact sweep`
    ("coupling.commands.network",),  # `pneumact network`: control networks
    ("coupling.commands.chip",),  # `pneumact chip`: a ParchMint chip as a control network
    ("coupling.commands",),  # the click group, main() and the other commands
)

#: Libraries (and heavy parts of our own) that may be imported inside functions.
#: scipy's optimize/integrate/interpolate/sparse cost 0.2-0.6 s of import each, so they are imported
#: where they are used and ``pneumact --help`` stays fast (:func:`test_cli_import_is_light`).
HEAVY = (
    "gmsh",
    "skfem",
    "matplotlib",
    "pyvista",
    "PIL",
    "vtkmodules",
    "dask",
    "distributed",
    "fem.forms",
    "fem.newton",
    "fem.load_path",
    "fem.sweep",
    "fem.export",
    "fem.contact",
    "fem.contact_sweep",
    "fem.contact_location",
    "meshio",
    "argparse",
    "scipy.optimize",
    "scipy.integrate",
    "scipy.interpolate",
    "scipy.sparse",
)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(name: str, module: str, path: Path, node: ast.ImportFrom | None = None) -> str:
    if node is None or node.level == 0:
        return name
    base = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([name] if name else []))


def _imports(module: str, path: Path) -> list[tuple[str, bool, int]]:
    """(imported module, at module level?, line) for every import of ``module``; ``from a import
    b`` counts as an import of ``a.b`` when that is a module of ours, else of ``a``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    top = {id(n) for n in tree.body}
    for n in tree.body:  # `if TYPE_CHECKING:` blocks are module level
        if isinstance(n, ast.If):
            top.update(id(m) for m in ast.walk(n))
    found = []
    for node in ast.walk(tree):
        level = id(node) in top
        if isinstance(node, ast.Import):
            found += [(a.name, level, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(node.module or "", module, path, node)
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.append((sub if sub in MODULES else base, level, node.lineno))
    return found


def _graph() -> dict[str, set[str]]:
    return {m: {name for name, _, _ in _imports(m, p) if name in MODULES and name != m} for m, p in MODULES.items()}


def _layer(module: str) -> int | None:
    for i, prefixes in enumerate(COUPLING_LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    return None


@pytest.mark.parametrize(
    "package, forbidden",
    [
        ("pneumact_common", {"fem", "cfd_surrogate", "coupling"}),
        ("fem", {"cfd_surrogate", "coupling"}),
        ("cfd_surrogate", {"fem", "coupling"}),
    ],
)
def test_stages_do_not_import_each_other(package, forbidden):
    bad = [
        (m, name)
        for m, p in MODULES.items()
        if m.split(".")[0] == package
        for name, _, _ in _imports(m, p)
        if name.split(".")[0] in forbidden
    ]
    assert not bad


def test_no_import_cycle():
    """Tarjan's strongly connected components of the module import graph: all of size 1."""
    graph = _graph()
    index, low, stack, on, sccs, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            sccs.append(comp)

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert [c for c in sccs if len(c) > 1] == []


def test_every_coupling_module_has_a_layer():
    missing = [m for m in MODULES if m.startswith("coupling.") and _layer(m) is None]
    assert not missing, f"add these modules to COUPLING_LAYERS in tests/test_layering.py: {missing}"


def test_no_coupling_module_imports_a_higher_layer():
    bad = []
    for m, targets in _graph().items():
        lm = _layer(m)
        if lm is None:
            continue
        for t in targets:
            lt = _layer(t)
            if lt is not None and lt > lm:
                bad.append(f"{m} (layer {lm}) imports {t} (layer {lt})")
    assert not bad


def test_system_imports_only_fem_curve_and_cfd_surrogate():
    """coupling.system is the physics: no design, files, pipeline; of fem only the result type
    (and the unit formatter for its messages)."""
    bad = []
    for m, p in MODULES.items():
        if not m.startswith("coupling.system"):
            continue
        for name, _, line in _imports(m, p):
            top = name.split(".")[0]
            if top in PACKAGES and not (
                name.startswith("coupling.system")
                or name == "fem.curve"
                or name in ("coupling.units", "coupling.reference")
                or top in ("cfd_surrogate", "pneumact_common")
            ):
                bad.append(f"{m}:{line} imports {name}")
    assert not bad


def test_function_local_imports_are_heavy_libraries_only():
    bad = [
        f"{m}:{line} imports {name} inside a function"
        for m, p in MODULES.items()
        if m.startswith("coupling")
        for name, at_top, line in _imports(m, p)
        if not at_top and not any(name == h or name.startswith(h + ".") for h in HEAVY)
    ]
    assert not bad


def test_light_modules_do_not_import_gmsh_or_skfem():
    code = (
        "import sys, fem, fem.curve, cfd_surrogate.valve_map, coupling.system, coupling.files.tables, "
        "coupling.design; bad = [m for m in ('gmsh', 'skfem') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_cli_import_is_light():
    """``pneumact --help`` imports the command line only: none of the heavy libraries (they are
    imported where they are used; benchmarks/bench_startup.py, which lists them, measures the time)."""
    from benchmarks.bench_startup import HEAVY

    code = (
        f"import sys, coupling.commands; bad = [m for m in {HEAVY!r} if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr


def test_every_test_file_mirrors_a_module_or_package():
    """``tests/<package path>/test_<name>.py`` tests ``<package path>/<name>.py`` or the package
    ``<package path>/<name>/``, and ``test_<name>_<aspect>.py`` one aspect of it (a file per aspect
    keeps a large module's tests apart); whole-command runs live in ``tests/integration/`` and
    checks of the whole repository (``tests/test_*.py``) at the top."""
    tests = ROOT / "tests"
    offenders = []
    for path in sorted(tests.rglob("test_*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[1] == "integration" or len(rel.parts) == 2:
            continue
        where = ROOT.joinpath(*rel.parts[1:-1])
        words = path.stem.removeprefix("test_").split("_")
        names = ["_".join(words[:k]) for k in range(len(words), 0, -1)]
        if not any((where / f"{n}.py").is_file() or (where / n / "__init__.py").is_file() for n in names):
            offenders.append(rel.as_posix())
    print("\n".join(offenders))
    assert not offenders, (
        f"test files that mirror no module or package (move them, or to tests/integration/): {offenders}"
    )
