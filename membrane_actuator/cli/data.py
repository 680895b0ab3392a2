"""``data``: what ships with the package, by name."""
import argparse
import json

from .options import add_json

NAME = "data"
HELP = "list the shipped scenes, tables, examples and device profiles"
DESCRIPTION = ("List the data that ship with the package, one line each: replay scenes, the "
               "controller's table, example test data and material files, Modbus device "
               "profiles. Every option that reads such a file (--scene, --table, --heights, "
               "fit's data, --material-file, --device-profile) also takes its name.")
EXAMPLES = """
data
data --json
"""
HEADINGS = {"scenes": "scenes (replay --scene, stream --scene)",
            "tables": "tables (table-info, stream --table, a scene's membrane.table)",
            "examples": "examples (fit's data, --material-file, stream --heights)",
            "devices": "device profiles (--device-profile)"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    add_json(p, "a list of {kind, name, path, description}")


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane_actuator.data_paths import (default_table_origin, default_table_path,
                                              describe, listing)
    rows = [{"kind": kind, "name": name, "path": path, "description": describe(path)}
            for kind, name, path in listing()]
    mine = default_table_path()
    if default_table_origin(mine) == "user":  # the name "default" now means the user's table
        for r in rows:
            if (r["kind"], r["name"]) == ("tables", "default"):
                r["name"], r["description"] = "default (shipped)", (
                    r["description"] + "; not in use: your own table is the default")
        rows.insert(next(i for i, r in enumerate(rows) if r["kind"] == "tables"),
                    {"kind": "tables", "name": "default", "path": mine,
                     "description": "your own default table (table --as-default), every "
                                    "command's in place of the shipped one"})
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    kind = None
    for r in rows:
        if r["kind"] != kind:
            kind = r["kind"]
            print(("\n" if r is not rows[0] else "") + HEADINGS[kind])
        print(f"  {r['name']:{width}}  {r['description']}")
    return 0
