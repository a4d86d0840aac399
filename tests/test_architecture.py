"""The layout's rules, read from the source (docs/architecture.md): imports run one way between
the film, the solid bodies and the engine, the film and the solid bodies import neither each
other (what both need of a grid is in ``taichi_lube.grid``, which imports nothing of the
package), nothing imports in a circle, and the physics never imports the visual output."""

import ast
import os
import sys

import pytest

ROOT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "taichi_lube")


def _modules():
    out = {}
    for folder, _, files in os.walk(ROOT):
        for f in files:
            if f.endswith(".py"):
                path = os.path.join(folder, f)
                rel = os.path.relpath(path, os.path.dirname(ROOT))[:-3].replace(os.sep, ".")
                out[rel.removesuffix(".__init__")] = path
    return out


def _imports(name, path, modules):
    """Modules of taichi_lube (and of viz) that ``name`` imports anywhere, top level or inside
    functions; ``from pkg import x`` counts as importing ``pkg.x`` where that is a module."""
    package = name if path.endswith("__init__.py") else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(open(path).read())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.update(f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names)
    return {t for t in found if (t in modules or t.split(".")[0] == "viz") and t != name}


MODULES = _modules()
GRAPH = {m: _imports(m, p, MODULES) for m, p in MODULES.items()}


def test_the_graph_is_read():
    assert {"taichi_lube.film", "taichi_lube.film.skirt"} <= GRAPH["taichi_lube.engine.models"]
    assert "taichi_lube.film.balance" in GRAPH["taichi_lube.film.kernels"]
    # a function-level relative import of a top-level module, as the rules below must see it
    assert "taichi_lube.grid" in GRAPH["taichi_lube.solid.deformation"]


@pytest.mark.parametrize("package, forbidden", [
    ("taichi_lube.film", ("taichi_lube.solid", "taichi_lube.engine", "taichi_lube.config", "taichi_lube.case",
                          "taichi_lube.cli", "taichi_lube.sweep")),
    ("taichi_lube.solid", ("taichi_lube.film", "taichi_lube.engine", "taichi_lube.config", "taichi_lube.case",
                           "taichi_lube.cli", "taichi_lube.sweep")),
    ("taichi_lube.engine", ("taichi_lube.cli", "taichi_lube.sweep")),
    ("taichi_lube.grid", ("taichi_lube",)),     # the shared grid utilities import nothing of the package
])
def test_imports_run_one_way(package, forbidden):
    bad = [(m, t) for m, ts in GRAPH.items() if m == package or m.startswith(package + ".")
           for t in ts if any(t == f or t.startswith(f + ".") for f in forbidden)]
    assert not bad, bad


def test_only_the_cli_imports_the_visual_output():
    # the CLI imports viz lazily for its viz commands; the physics never does
    assert {m for m, ts in GRAPH.items() if any(t.split(".")[0] == "viz" for t in ts)} == {"taichi_lube.cli"}


def test_no_module_imports_another_in_a_circle():
    # the top-level package re-exports the API; a module's "from .. import runtime" is an
    # import of taichi_lube.runtime, not of the package
    edges = {m: {t for t in ts if t in MODULES and t != "taichi_lube"} for m, ts in GRAPH.items()}
    state, cycles = {}, []

    def visit(m, path):
        state[m] = "open"
        for t in sorted(edges[m]):
            if state.get(t) == "open":
                cycles.append(path[path.index(t):] + [t])
            elif t not in state:
                visit(t, path + [t])
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    assert not cycles, cycles


def test_tests_import_the_installed_package():
    """The suite tests what users install: ``taichi_lube`` and ``viz`` come from the installed
    distribution (its RECORD lists the very files imported), not from the checkout on
    ``sys.path``. An editable install is allowed for development, never in CI."""
    import json
    from importlib import metadata

    import taichi_lube
    import viz

    dist = metadata.distribution("taichi-lube")
    direct = dist.read_text("direct_url.json")
    editable = bool(direct and json.loads(direct).get("dir_info", {}).get("editable"))
    checkout = os.path.dirname(ROOT)
    assert checkout not in [os.path.abspath(p or os.getcwd()) for p in sys.path] or editable, \
        "the checkout is on sys.path: the tests would import the source tree"
    if editable:
        assert os.environ.get("CI") != "true", "CI must test a non-editable install"
        return
    # the tests' CLI subprocesses, started from the checkout, see the installed package too
    import subprocess
    seen = subprocess.run([sys.executable, "-c", "import taichi_lube; print(taichi_lube.__file__)"],
                          cwd=checkout, capture_output=True, text=True, check=True).stdout.strip()
    assert os.path.abspath(seen) == os.path.abspath(taichi_lube.__file__), seen
    shipped = {os.path.abspath(str(dist.locate_file(f))) for f in dist.files}
    for module in (taichi_lube, viz):
        assert os.path.abspath(module.__file__) in shipped, \
            f"{module.__name__} imported from {module.__file__}, not from the installed wheel"
    # and the wheel holds every module and case file of the source tree
    shipped_rel = {str(f).replace("/", os.sep) for f in dist.files}
    missing = []
    for package in ("taichi_lube", "viz"):
        for folder, _, files in os.walk(os.path.join(checkout, package)):
            for f in files:
                if f.endswith((".py", ".toml")):
                    rel = os.path.relpath(os.path.join(folder, f), checkout)
                    if rel not in shipped_rel:
                        missing.append(rel)
    assert not missing, f"the installed package lacks {missing}"
