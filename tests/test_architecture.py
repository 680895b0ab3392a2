"""The house of docs/architecture.md, enforced on the source.

Every module's imports are parsed (not run), those inside functions too: an
import that points up a floor, a private name or a compiled kernel taken
across packages, GPL code outside its one module, or a cycle anywhere fails
with the lines. The table of where a new thing goes is checked against the
registries it names."""
import ast
import os
import re

import pytest

from conftest import ROOT

pytestmark = pytest.mark.nojit

# floors, lowest first; the longest matching prefix wins
FLOORS = {
    "membrane.kernels": 0,  # the compiled core
    "membrane": 1,  # the model's Python API, its laws and tables
    "membrane.applications": 2, "membrane.verification": 2,  # built on the model
    "controller.errors": 3, "controller.kernels": 3, "controller.control": 3,
    "controller.plant": 3,  # the simulated plant and effects (beside the control law)
    "controller.link": 4,
    "controller.replay": 5,
    "controller": 6,  # the package's facade
    "membrane_actuator": 7,  # reports, shipped data
    "membrane_actuator.cli": 8,
    "cli": 9, "membrane_actuator.__main__": 9,  # the entry points: cli.py, python -m
}
PACKAGES = ("membrane", "controller", "membrane_actuator")
PRIVATE_ATTRIBUTES = ("_mat", "_contact", "_guess", "_scan", "_shot")  # Membrane's internals
GPL = ("felupe", "tensortrax")


def floor(module):
    best = None
    for prefix, level in FLOORS.items():
        if module == prefix or module.startswith(prefix + "."):
            if best is None or len(prefix) > len(best[0]):
                best = (prefix, level)
    return None if best is None else best[1]


def sources():
    """(module name, path) of every module of the three packages and cli.py."""
    for package in PACKAGES:
        for folder, dirs, files in os.walk(os.path.join(ROOT, package)):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            if "__init__.py" not in files:
                continue
            base = os.path.relpath(folder, ROOT).replace(os.sep, ".")
            for name in sorted(files):
                if name.endswith(".py"):
                    module = base if name == "__init__.py" else f"{base}.{name[:-3]}"
                    yield module, os.path.join(folder, name)
    yield "cli", os.path.join(ROOT, "cli.py")


MODULES = dict(sources())


def _type_checking_only(tree):
    """The import nodes under `if TYPE_CHECKING:` (read by a type checker, never run)."""
    inert = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING",
                                                                    "typing.TYPE_CHECKING"):
            inert.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return inert


def imports(module, path, executed_only=False):
    """(line, imported module, imported names) of every import in the file,
    at any depth; `from A import b` also yields A.b (a module or a name).
    executed_only: leave out the imports a type checker alone reads."""
    tree = ast.parse(open(path).read(), path)
    inert = _type_checking_only(tree) if executed_only else set()
    package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
    for node in ast.walk(tree):
        if id(node) in inert:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            names = tuple(a.name for a in node.names)
            if node.module is not None:  # `from . import x` imports only the module x
                yield node.lineno, base, names
            for name in names:
                yield node.lineno, f"{base}.{name}", ()


def relpath(path):
    return os.path.relpath(path, ROOT)


def test_floors_cover_every_module():
    assert [m for m in MODULES if floor(m) is None] == []


def test_imports_point_down():
    wrong = []
    for module, path in MODULES.items():
        mine = floor(module)
        for line, target, _ in imports(module, path):
            theirs = floor(target)
            if theirs is not None and theirs > mine:
                wrong.append(f"{relpath(path)}:{line} ({module}, floor {mine}) imports "
                             f"{target} (floor {theirs})")
    assert not wrong, "\n".join(wrong)


def _is_private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_no_private_names_or_kernels_cross_packages():
    wrong = []
    for module, path in MODULES.items():
        home = module.split(".")[0]
        for line, target, names in imports(module, path):
            top = target.split(".")[0]
            if top == home or top not in PACKAGES:
                continue
            private = [p for p in target.split(".")[1:] if _is_private(p)]
            private += [n for n in names if _is_private(n)]
            if private or target.split(".")[1:2] == ["kernels"]:
                wrong.append(f"{relpath(path)}:{line} imports {target} {private or 'kernels'}")
        if home != "membrane":
            text = open(path).read()
            for attr in PRIVATE_ATTRIBUTES:
                for m in re.finditer(rf"\.{attr}\b", text):
                    wrong.append(f"{relpath(path)}: uses membrane's private {attr} at offset "
                                 f"{m.start()}")
    assert not wrong, "\n".join(wrong)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The checker itself: a model module that imports the controller is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("import math\ndef f():\n    from controller import ForceController\n")
    found = [(t, floor(t)) for _, t, _ in imports("membrane.bad", str(bad))]
    assert ("controller", 6) in found and floor("membrane.bad") == 1


def test_gpl_solid_fe_stays_in_its_module():
    """felupe and tensortrax (GPL-3.0-or-later, the optional fe extra) are
    imported by membrane/applications/solid_fe.py alone, and it only by the
    crosscheck command and the validity map's report: nothing a solve, a
    table or the controller loads reaches GPL code."""
    takers, users = set(), set()
    for module, path in MODULES.items():
        for _, target, names in imports(module, path):
            if target.split(".")[0] in GPL:
                takers.add(module)
            if target == "membrane.applications.solid_fe":
                users.add(module)
    assert takers == {"membrane.applications.solid_fe"}
    assert users <= {"membrane_actuator.cli.crosscheck", "membrane_actuator.studies.validity_map"}


def import_graph():
    """module -> the project's modules its imports execute: the imported
    module and its packages, less the importer's own packages (already
    initialised when it runs)."""
    graph = {}
    for module, path in MODULES.items():
        own = {".".join(module.split(".")[:k]) for k in range(1, module.count(".") + 1)}
        if path.endswith("__init__.py"):
            own.add(module)
        edges = set()
        for _, target, _ in imports(module, path, executed_only=True):
            while target and target not in MODULES:
                target = target.rpartition(".")[0]  # a name imported from a module
            parts = target.split(".") if target else []
            for k in range(1, len(parts) + 1):
                step = ".".join(parts[:k])
                if step in MODULES and step not in own and step != module:
                    edges.add(step)
        graph[module] = edges
    return graph


def cycles(graph):
    """Every strongly connected set of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = []
            while True:
                w = stack.pop()
                on.discard(w)
                part.append(w)
                if w == v:
                    break
            if len(part) > 1:
                found.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycle_anywhere():
    """Imports inside functions count: a cycle that only closes at run time
    is still two modules that cannot be understood, or moved, apart."""
    assert cycles(import_graph()) == []


def test_type_checking_imports_close_no_cycle_but_still_point_down(tmp_path):
    """An import under `if TYPE_CHECKING:` never runs, so it is no edge of the
    import graph; it is still an import for the floors."""
    hinted = tmp_path / "hinted.py"
    hinted.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                      "    from controller import ForceController\nimport math\n")
    every = [t for _, t, _ in imports("membrane.hinted", str(hinted))]
    run = [t for _, t, _ in imports("membrane.hinted", str(hinted), executed_only=True)]
    assert "controller" in every and "controller" not in run and "math" in run


def test_the_cycle_search_finds_one():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


# ---------------------------------------------------------------- the doc's table
def _doc_rows():
    text = open(os.path.join(ROOT, "docs", "architecture.md")).read()
    table = text[text.index("## Where a new thing goes"):]
    rows = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 2 and cells[0] not in ("new", "---"):
            rows[cells[0]] = re.findall(r"`([\w/.]+(?:\.py|/))`", cells[1])
    return rows


def _module_file(obj):
    import inspect
    return relpath(inspect.getsourcefile(obj))


def test_the_doc_table_names_the_files_the_registries_live_in():
    """Each row of docs/architecture.md's table names real files, and where
    the kind has a registry, every registered entry's code lives in a file
    the row names (so the row says truthfully what adding one touches)."""
    from controller.control import law
    from controller.link.protocols import PROTOCOLS
    from controller.plant.effects import EFFECTS
    from membrane.contact import CONTACTS
    from membrane.materials import ALIASES, MATERIALS
    rows = _doc_rows()
    assert set(rows) == {"material law", "contact law", "control law", "protocol",
                         "replay effect", "command", "report"}
    for kind, files in rows.items():
        missing = [f for f in files if not os.path.exists(os.path.join(ROOT, f))]
        assert files and not missing, f"{kind}: {files}, missing {missing}"
    registered = {
        "material law": list(MATERIALS.values()) + list(ALIASES.values()),
        "contact law": list(CONTACTS.values()),
        "control law": [law.OpenLoop, law.ClosedLoop],
        "protocol": list(PROTOCOLS.values()),
        "replay effect": list(EFFECTS.values()),
    }
    for kind, entries in registered.items():
        for entry in entries:
            home = _module_file(entry)
            assert home in rows[kind] or os.path.dirname(home) + "/" in rows[kind], \
                f"{kind} {entry.__name__}: defined in {home}, which the row does not name"
    # a law's kernel branch: its id is one the kernel module dispatches on,
    # its parameters' type one the integrator has a wrapper for
    from membrane.kernels.integrator import WRAPPERS
    kernel = open(os.path.join(ROOT, "membrane", "kernels", "materials.py")).read()
    for cls in MATERIALS.values():
        for m in cls.example():
            code = int(m.parameters()[0])
            assert re.search(rf"^[A-Z_]+ = {code}\b", kernel, re.M), cls.name
            assert type(m.parameters()) in WRAPPERS, cls.name
