"""The import graph of warp_ep and its kernels: which import cycles exist, and that no new one
appears.

Every module under warp_ep/ and kernels/ (installed as warp_ep.kernels) is parsed with ast; each
``import`` and ``from ... import`` at any depth counts, deferred imports inside functions
included (a cycle through a deferred import still ties the two modules together: neither can be
understood, tested or moved without the other), except those under ``if TYPE_CHECKING:``, which
never run. Relative imports are resolved against the importing module's package; ``from P
import N`` is an edge to the module P.N where that is a module, else to P. Only edges between
the project's own modules are kept (imports by name through importlib, as warp_ep's lazy
attributes and the sweep's task registry do, are not seen). The cycles reported are the
graph's elementary cycles (Johnson's algorithm), each written from its alphabetically first
module, in import order.

The rule that kernels/ imports nothing from the host package, statement by statement, is
tests/test_source_rules.py's; here it is checked once more on the resolved graph, where it also
means that every import inside kernels/ names a module that exists there.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"warp_ep": ROOT / "warp_ep", "warp_ep.kernels": ROOT / "kernels"}

#: The import cycles of the tree, each closed by a deferred import (inside a function), kept
#: until the modules are regrouped into packages that depend one way. Each is written from its
#: alphabetically first module, in import order. A cycle not in this list fails the test; one
#: that is gone may be deleted from it.
KNOWN_CYCLES = {
    # batch.py imports the engine's host side (simd.simulate_simd) at the top; simd.py takes the
    # floating-origin slide and span back from batch.py inside _set_floating_origin
    ("warp_ep.batch", "warp_ep.simd"),
    # grasp_humanoid.py builds on grasp.py's plan and helpers at the top; grasp.py's run_grasp
    # hands model="humanoid" to grasp_humanoid.plan_humanoid_grasp inside the function
    ("warp_ep.grasp", "warp_ep.grasp_humanoid"),
    # design.py samples the axes that spec.py defines (top-level import); spec.py's _axis
    # asks design.grid_values for an integer grid axis's values, to reject repeated ones
    ("warp_ep.sweep.design", "warp_ep.sweep.spec"),
}


def module_files(packages: dict[str, Path] = PACKAGES) -> dict[str, Path]:
    """{dotted module name: path} of every .py file under each package root."""
    modules = {}
    for name, root in packages.items():
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            dotted = ".".join((name, *parts))
            # a sub-package that is also a package root of its own (kernels/ as warp_ep.kernels)
            modules.setdefault(dotted, path)
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def import_nodes(tree: ast.AST):
    """Every Import / ImportFrom node of ``tree`` at any depth, skipping ``if TYPE_CHECKING:``
    bodies (their ``else`` branches run and are kept)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        stack.extend(ast.iter_child_nodes(node))


def resolve(node: ast.Import | ast.ImportFrom, module: str, is_package: bool,
            modules: set[str]) -> set[str]:
    """The project modules that ``node``, found in ``module``, imports."""
    targets = set()
    if isinstance(node, ast.Import):
        for alias in node.names:
            name = alias.name
            while name and name not in modules:  # `import a.b.c` of a non-module attribute
                name = name.rpartition(".")[0]
            if name:
                targets.add(name)
        return targets
    if node.level:
        package = module if is_package else module.rpartition(".")[0]
        parts = package.split(".")
        if node.level - 1 > len(parts) - 1:
            raise ValueError(f"{module}: relative import beyond the top package")
        base = ".".join(parts[:len(parts) - (node.level - 1)])
        source = f"{base}.{node.module}" if node.module else base
    else:
        source = node.module or ""
    for alias in node.names:
        if f"{source}.{alias.name}" in modules:
            targets.add(f"{source}.{alias.name}")
        elif source in modules:
            targets.add(source)
    return targets


def import_graph(packages: dict[str, Path] = PACKAGES) -> dict[str, set[str]]:
    """{module: the project modules it imports} (no self-edges)."""
    files = module_files(packages)
    names = set(files)
    graph = {}
    for module, path in files.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        is_package = path.name == "__init__.py"
        edges = set()
        for node in import_nodes(tree):
            edges |= resolve(node, module, is_package, names)
        edges.discard(module)
        graph[module] = edges
    return graph


def elementary_cycles(graph: dict[str, set[str]]) -> set[tuple[str, ...]]:
    """Every elementary cycle of ``graph`` (Johnson 1975), each as a tuple of modules in import
    order starting from its alphabetically first one."""
    cycles = set()
    order = sorted(graph)
    for i, start in enumerate(order):
        allowed = set(order[i:])  # cycles through `start` and later nodes only: each found once
        blocked, blocked_by, path = set(), {}, []

        def unblock(node):
            blocked.discard(node)
            for other in blocked_by.pop(node, set()):
                if other in blocked:
                    unblock(other)

        def circuit(node) -> bool:
            found = False
            path.append(node)
            blocked.add(node)
            for nxt in sorted(graph[node] & allowed):
                if nxt == start:
                    cycles.add(tuple(path))
                    found = True
                elif nxt not in blocked and circuit(nxt):
                    found = True
            if found:
                unblock(node)
            else:
                for nxt in graph[node] & allowed:
                    blocked_by.setdefault(nxt, set()).add(node)
            path.pop()
            return found

        circuit(start)
    return cycles


def describe(cycles) -> str:
    return "\n".join(" -> ".join((*c, c[0])) for c in sorted(cycles))


def test_the_detector_finds_a_planted_cycle(tmp_path):
    """A small package with a cycle through a deferred relative import, one through a top-level
    absolute one, an acyclic branch, a ``TYPE_CHECKING`` import that would close a third, and a
    sub-package installed under another name (as kernels/ is)."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    ext = tmp_path / "ext"
    ext.mkdir()
    files = {
        pkg / "__init__.py": "from .a import f\n",
        pkg / "a.py": "import os\n\ndef f():\n    from .b import g\n    return g()\n",
        pkg / "b.py": "from . import c\n\ndef g():\n    from pkg.a import f\n    return f\n",
        pkg / "c.py": "from .sub.leaf import x\nfrom pkg.ext import helper\n",
        pkg / "d.py": "import pkg.e\n",
        pkg / "e.py": ("from typing import TYPE_CHECKING\nimport pkg.d\nif TYPE_CHECKING:\n"
                       "    from .c import x\n"),
        pkg / "sub" / "__init__.py": "",
        pkg / "sub" / "leaf.py": "x = 1\n\ndef late():\n    from .. import c\n",
        ext / "__init__.py": "from .helper import helper\n",
        ext / "helper.py": "def helper():\n    from ..d import go\n",
    }
    for path, text in files.items():
        path.write_text(text)
    graph = import_graph({"pkg": pkg, "pkg.ext": ext})
    assert graph["pkg"] == {"pkg.a"}
    assert graph["pkg.b"] == {"pkg.a", "pkg.c"}
    assert graph["pkg.c"] == {"pkg.sub.leaf", "pkg.ext.helper"}
    assert graph["pkg.e"] == {"pkg.d"}  # the TYPE_CHECKING import does not count
    assert graph["pkg.ext.helper"] == {"pkg.d"}  # `..` from the installed name pkg.ext
    assert elementary_cycles(graph) == {("pkg.a", "pkg.b"), ("pkg.d", "pkg.e"),
                                        ("pkg.c", "pkg.sub.leaf")}


def test_no_new_import_cycles():
    graph = import_graph()
    assert len(graph) > 50 and "warp_ep.kernels.simd" in graph and "warp_ep.sweep.spec" in graph
    found = elementary_cycles(graph)
    new = found - KNOWN_CYCLES
    assert not new, "new import cycles (break them, or list them in KNOWN_CYCLES):\n" + describe(new)


def test_kernels_depend_on_nothing_in_warp_ep():
    """The kernels are the physics, written once: inside warp_ep.kernels every import resolves to
    another kernels module, never to the host package built on them."""
    graph = import_graph()
    outside = {(m, t) for m, targets in graph.items() if m.startswith("warp_ep.kernels")
               for t in targets if not t.startswith("warp_ep.kernels")}
    assert outside == set()
    assert graph["warp_ep.kernels"] >= {"warp_ep.kernels.simd", "warp_ep.kernels.simd_step"}
