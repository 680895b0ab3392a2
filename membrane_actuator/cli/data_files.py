"""Input files by path or by the name of a shipped one (the data command lists them)."""
import argparse
import os

SINGULAR = {"scenes": "scene", "tables": "table", "examples": "example",
            "devices": "device profile"}


def data_file(*kinds):
    """Return an argparse type for an input file.

    Its path, or where no file of that path exists the name of a shipped one of these kinds (a
    bare name or the path the docs write, scenes/exp2_ideal.toml); `data` lists them.
    """
    def data_file(value):
        from membrane_actuator.data_paths import find
        found = find(value, *kinds)
        if found == value and not os.path.exists(value) and not os.path.splitext(value)[1] \
                and os.sep not in value:
            what = " or ".join(SINGULAR[k] for k in kinds)
            raise argparse.ArgumentTypeError(f"{value!r}: no such file, nor a shipped {what} "
                                             "(the data command lists them)")
        return found
    return data_file
