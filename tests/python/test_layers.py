"""The add-on's floors (issue 20), read from the code with `ast`: the import graph of the
modules of addon/tetdeform has no cycle (function-level imports included), no module takes an
underscored name from another one (by `from .x import _y` or as `x._y`), and each module imports
only modules of its own floor or the floors beneath it."""
import ast
import os

import pytest

ADDON = os.path.join(os.path.dirname(__file__), "..", "..", "addon", "tetdeform")
PACKAGE = "tetdeform"
# Floors from the bottom; a module imports only modules of its floor or a lower one. The
# compiled module (tetdeform._native) is loaded by api.loader alone.
FLOORS = [
    ["mesher"],
    ["api.loader", "api.validate", "api.mesh", "api.embedding", "api.meshing", "api.learning",
     "api.deform", "api.session", "api.morph", "api.transfer", "api.meshik", "api"],
    ["skinning", "helpers", "regions"],
    # the shared floor: what every workflow stands on; it imports no workflow
    ["common", "stored_bind", "shapes", "example_poses", "gathering", "results", "panels",
     "animation_io"],
    ["properties"],
    ["operators", "binding", "bake", "morph", "morph_bake", "deformation_transfer", "learning",
     "live"],
    ["ui"],
    [""],  # the package's __init__: registers everything
]
FLOOR = {module: level for level, modules in enumerate(FLOORS) for module in modules}
NATIVE = f"{PACKAGE}._native"


def module_names():
    """{dotted name inside the package ('' for __init__): path} of every module."""
    found = {}
    for folder, dirs, files in os.walk(ADDON):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for file in files:
            if file.endswith(".py"):
                relative = os.path.relpath(os.path.join(folder, file), ADDON)[:-3]
                parts = relative.split(os.sep)
                if parts[-1] == "__init__":
                    parts = parts[:-1]
                found[".".join(parts)] = os.path.join(folder, file)
    return found


MODULES = module_names()


def resolve(module, node):
    """The dotted package-relative name an ImportFrom's module part refers to."""
    package = module.split(".") if os.path.basename(MODULES[module]) == "__init__.py" \
        else module.split(".")[:-1]
    package = [p for p in package if p]
    base = package[:len(package) - (node.level - 1)] if node.level > 1 else package
    return ".".join(base + ([node.module] if node.module else []))


def imports(module):
    """[(imported module, [names taken from it], line)] and {local name: module} of module."""
    tree = ast.parse(open(MODULES[module]).read(), MODULES[module])
    edges, bound = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            target = resolve(module, node)
            for alias in node.names:
                child = f"{target}.{alias.name}" if target else alias.name
                if child in MODULES or child == NATIVE[len(PACKAGE) + 1:]:
                    edges.append((child, [], node.lineno))
                    bound[alias.asname or alias.name] = child
                else:
                    edges.append((target, [alias.name], node.lineno))
    return tree, edges, bound


def test_every_module_is_on_a_floor():
    assert sorted(set(MODULES) - set(FLOOR)) == [], "put new modules on a floor in FLOORS"


def test_no_underscored_name_crosses_modules():
    crossings = []
    for module in MODULES:
        tree, edges, bound = imports(module)
        for target, names, line in edges:
            if target == "_native" and module == "api.loader":
                continue
            taken = names or [target.split(".")[-1]]
            crossings += [f"{module}:{line} imports {n} from {target or PACKAGE}" for n in taken
                          if n.startswith("_") and not n.startswith("__")]
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in bound and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                crossings.append(f"{module}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert crossings == []


def graph():
    edges = {}
    for module in MODULES:
        _tree, found, _bound = imports(module)
        edges[module] = sorted({t for t, _n, _l in found if t in MODULES and t != module})
    return edges


def test_the_import_graph_has_no_cycle():
    edges, state, cycles = graph(), {}, []

    def visit(module, path):
        state[module] = "open"
        for target in edges[module]:
            if state.get(target) == "open":
                cycles.append(" -> ".join(path[path.index(target):] + [target]))
            elif target not in state:
                visit(target, path + [target])
        state[module] = "done"

    for module in sorted(edges):
        if module not in state:
            visit(module, [module])
    assert cycles == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_a_module_imports_nothing_above_its_floor(module):
    above = [t for t in graph()[module]
             if t in FLOOR and module in FLOOR and FLOOR[t] > FLOOR[module]]
    assert above == [], f"{module} (floor {FLOOR.get(module)}) imports {above}"
