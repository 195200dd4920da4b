"""Rules of the source tree that no behaviour test would catch: the kernels stand alone (they
are the physics, written once; the host package builds on them, never the other way), and no
module reads a WARP_EP_* environment variable (every choice is a Python argument or a
command-line option, so a run is described by its call alone)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
KERNELS = sorted((ROOT / "kernels").glob("*.py"))
PACKAGE = sorted((ROOT / "warp_ep").rglob("*.py"))


def imports_of_warp_ep(tree: ast.Module) -> list[str]:
    """The imports in ``tree`` that reach the warp_ep package from inside kernels/: by name, or
    relatively above kernels/ (which is installed as warp_ep.kernels, so ``..`` is warp_ep)."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names if a.name.split(".")[0] == "warp_ep"]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level >= 2 or (node.level == 0 and module.split(".")[0] == "warp_ep"):
                found.append("." * node.level + module)
    return found


def warp_ep_variable_names(tree: ast.Module) -> list[str]:
    """Every string in ``tree`` that begins with WARP_EP_: the name of such a variable has to
    appear as one to be read, whether through os.environ, os.getenv or a constant."""
    return [node.value for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and node.value.startswith("WARP_EP_")]


def parse(path: Path) -> ast.Module:
    return ast.parse(path.read_text(), filename=str(path))


def test_the_checks_find_what_they_look_for():
    """The two detectors on code that breaks the rules (else the tests below pass vacuously)."""
    tree = ast.parse("import warp_ep.errors\nfrom warp_ep import simd\nfrom .. import batch\n"
                     "from .step import RUNNING\nimport os\n"
                     "cap = os.environ.get('WARP_EP_CAP')\nname = f'WARP_EP_{cap}'\n")
    assert sorted(imports_of_warp_ep(tree)) == ["..", "warp_ep", "warp_ep.errors"]
    assert sorted(warp_ep_variable_names(tree)) == ["WARP_EP_", "WARP_EP_CAP"]
    assert len(KERNELS) > 10 and len(PACKAGE) > 30


@pytest.mark.parametrize("path", KERNELS, ids=lambda p: p.name)
def test_kernels_import_nothing_from_warp_ep(path):
    assert imports_of_warp_ep(parse(path)) == []


@pytest.mark.parametrize("path", KERNELS + PACKAGE, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_reads_a_warp_ep_environment_variable(path):
    assert warp_ep_variable_names(parse(path)) == []
