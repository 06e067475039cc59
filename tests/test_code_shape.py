"""The shape of the code: the solver modules of fem/ take a problem, an options object and
callbacks (no function or method there, public or private, ``self`` excluded, has more than 8
parameters, nor any public function, method or constructor elsewhere in fem/: one known exception,
listed), and no module of any package is over 600 lines."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FEM = ROOT / "fem"
PACKAGES = ("pneumact_common", "fem", "cfd_surrogate", "coupling")
SOLVERS = ("newton", "load_path", "load_path_state", "sweep", "volume_control", "contact_sweep", "contact_location")


def _parameters(node: ast.FunctionDef) -> int:
    a = node.args
    names = [p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [p.arg for p in (a.vararg, a.kwarg) if p is not None]
    return len(names) - (1 if names[:1] in (["self"], ["cls"]) else 0)


@pytest.mark.parametrize("module", SOLVERS)
def test_no_solver_function_has_more_than_eight_parameters(module):
    tree = ast.parse((FEM / f"{module}.py").read_text(encoding="utf-8"))
    wide = [
        f"{module}.{node.name} ({_parameters(node)})"
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and _parameters(node) > 8
    ]
    assert not wide, wide


#: Public functions still over the limit: a post-processing function of the mesh study (its
#: per-level arrays), not a solver entry point.
KNOWN_WIDE = {"convergence.study_from_values"}


def _public(tree):
    """Public functions and the methods (``__init__`` included) of public classes."""
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
            yield node.name, node
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            for item in node.body:
                if isinstance(item, ast.FunctionDef) and (item.name == "__init__" or not item.name.startswith("_")):
                    yield f"{node.name}.{item.name}", item


def test_no_public_fem_function_has_more_than_eight_parameters():
    wide = set()
    for path in sorted(FEM.glob("*.py")):
        for name, node in _public(ast.parse(path.read_text(encoding="utf-8"))):
            if _parameters(node) > 8:
                wide.add(f"{path.stem}.{name}")
    assert wide == KNOWN_WIDE


def test_no_module_is_over_600_lines():
    paths = sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))
    long = {
        p.relative_to(ROOT).as_posix(): n for p in paths if (n := len(p.read_text(encoding="utf-8").splitlines())) > 600
    }
    assert not long, long
