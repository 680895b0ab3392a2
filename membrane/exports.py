"""Re-exports that load their module on first use (PEP 562).

So that importing one part of a package does not import the rest (the command line's help and a
solve never pay for pyserial, pandas or the replay). Used by the __init__ of membrane, controller
and their subpackages.
"""
import importlib


def lazy_exports(package, where):
    """(__getattr__, __dir__, __all__) for a package whose public names live in its modules.

    Where maps name -> module path relative to the package.
    """

    def __getattr__(name: str):
        if name in where:
            value = getattr(importlib.import_module(f".{where[name]}", package), name)
            vars(importlib.import_module(package))[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return sorted(set(vars(importlib.import_module(package))) | set(where))

    return __getattr__, __dir__, sorted(where)
