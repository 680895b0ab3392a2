"""The import direction of docs/architecture.md, enforced on the source:
model (membrane) <- control law <- device link and replay <- reports <- cli.py.
Every module's imports are parsed (not run); an import that points up a
layer, or a private name taken across packages, fails with the line."""
import ast
import os
import re

import pytest

from conftest import ROOT

pytestmark = pytest.mark.nojit

# longest matching prefix wins
LAYERS = {
    "membrane": 0,
    "controller.errors": 1, "controller.interpolant": 1, "controller._interp": 1,
    "controller.setpoints": 1, "controller.law": 1, "controller.loop": 1,
    "controller.profile": 1,
    "controller": 2,  # the device link, the replay and the package facade
    "reports": 3,
    "cli": 4,
}
PACKAGES = ("membrane", "controller", "reports")
PRIVATE_ATTRIBUTES = ("_mat", "_contact", "_guess", "_scan", "_shot")  # Membrane's internals


def layer(module):
    best = None
    for prefix, level in LAYERS.items():
        if module == prefix or module.startswith(prefix + "."):
            if best is None or len(prefix) > len(best[0]):
                best = (prefix, level)
    return None if best is None else best[1]


def sources():
    for package in PACKAGES:
        for name in sorted(os.listdir(os.path.join(ROOT, package))):
            if name.endswith(".py"):
                module = package + ("" if name == "__init__.py" else "." + name[:-3])
                yield module, os.path.join(ROOT, package, name)
    yield "cli", os.path.join(ROOT, "cli.py")


def imports(module, path):
    """(line, imported module, imported names) of every import in the file."""
    tree = ast.parse(open(path).read(), path)
    package = module if path.endswith("__init__.py") else module.rpartition(".")[0]
    for node in ast.walk(tree):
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
            if node.module is not None:  # `from . import _interp` imports only the module
                yield node.lineno, base, names
            for name in names:
                yield node.lineno, f"{base}.{name}", ()


def test_layers_cover_every_module():
    for module, _ in sources():
        assert layer(module) is not None, module


def test_imports_point_down():
    wrong = []
    for module, path in sources():
        mine = layer(module)
        for line, target, _ in imports(module, path):
            theirs = layer(target)
            if theirs is not None and theirs > mine:
                wrong.append(f"{os.path.relpath(path, ROOT)}:{line} ({module}, layer {mine}) "
                             f"imports {target} (layer {theirs})")
    assert not wrong, "\n".join(wrong)


def test_no_private_names_cross_packages():
    wrong = []
    for module, path in sources():
        home = module.split(".")[0]
        for line, target, names in imports(module, path):
            if target.split(".")[0] == home or target.split(".")[0] not in PACKAGES + ("cli",):
                continue
            private = [p for p in target.split(".")[1:] if p.startswith("_")]
            private += [n for n in names if n.startswith("_")]
            if private:
                wrong.append(f"{os.path.relpath(path, ROOT)}:{line} imports {target} "
                             f"{private}")
        if home != "membrane":
            text = open(path).read()
            for attr in PRIVATE_ATTRIBUTES:
                for m in re.finditer(rf"\.{attr}\b", text):
                    wrong.append(f"{os.path.relpath(path, ROOT)}: uses membrane's private "
                                 f"{attr} at offset {m.start()}")
    assert not wrong, "\n".join(wrong)


def test_the_checker_sees_an_upward_import(tmp_path):
    """The checker itself: a model module that imports the controller is caught."""
    bad = tmp_path / "bad.py"
    bad.write_text("import math\nfrom controller import ForceController\n")
    found = [(t, layer(t)) for _, t, _ in imports("membrane.bad", str(bad))]
    assert ("controller", 2) in found and layer("membrane.bad") == 0


def test_gpl_solid_fe_stays_in_its_module():
    """felupe and tensortrax (GPL-3.0-or-later, the optional fe extra) are
    imported by membrane/solid_fe.py alone, and it by no module of the model
    that the rest imports: the cross-check command, the map script and their
    tests reach it; nothing else does."""
    gpl = ("felupe", "tensortrax")
    takers, users = [], []
    for module, path in sources():
        for line, target, _ in imports(module, path):
            if target.split(".")[0] in gpl:
                takers.append(module)
            if target == "membrane.solid_fe" or (target == "membrane" and module == "cli"
                                                  and "solid_fe" in open(path).read()):
                users.append(module)
    assert set(takers) == {"membrane.solid_fe"}
    assert set(users) <= {"cli", "reports.validity_map"}
    init = open(os.path.join(ROOT, "membrane", "__init__.py")).read()
    assert "solid_fe" not in init
