"""``table-info``: what a table holds, its metadata checked."""
import argparse
import json
import os

from .data_files import data_file
from .options import add_json

NAME = "table-info"
HELP = "print and check a table's metadata"
DESCRIPTION = ("Print what a lookup table holds (membrane, grid, solver, node statuses, where "
               "it came from) after checking its content and metadata hashes; a damaged or "
               "changed file is refused.")
EXAMPLES = """
table-info tables/default.parquet
table-info tables/default.parquet --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("file", type=data_file("tables"),
                   help="a table file (.parquet) written by the table command, or a shipped "
                        "name (default)")
    add_json(p, "the metadata as JSON")


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane import tables
    from membrane.materials import material_from_metadata
    meta = tables.load_table(args.file).metadata
    if args.json:
        print(json.dumps(meta, indent=2))
        return 0
    m, g = meta["membrane"], meta["grid"]
    contact = (m.get("contact") or {}).get("law", "frictionless")
    print(f"file          {args.file}")
    role = _default_role(args.file)
    if role:
        print(f"default       {role}")
    print(f"kind          {meta['kind']}{' (non-dimensional)' if meta['nondimensional'] else ''}")
    print(f"membrane      r0 = {m['radius_m'] * 1e3:g} mm, h = {m['thickness_m'] * 1e3:g} mm, "
          f"{material_from_metadata(m).describe()}, {contact} contact")
    print(f"grid          force 0 to {g['force']['max']:g} N x {g['force']['count']}, "
          f"{g['inner']['name']} 0 to {g['inner']['max']:g} {g['inner']['unit']} x "
          f"{g['inner']['count']}")
    print(f"solver        rtol {meta['solver']['rtol']:g}; {meta['solver']['method']}")
    counts = ", ".join(f"{k} {v}" for k, v in meta["status_counts"].items())
    print(f"nodes         {meta['rows']} ({counts})")
    print(f"made          {meta['created_utc']} by version {meta['package_version']}, "
          f"commit {meta['source_commit'] or 'unknown'}, in {meta['generation_seconds']} s")
    thick = meta.get("thick_sheet")
    if thick:
        print(f"thick sheet   {thick['unreliable_nodes']} of {thick['solved_nodes']} solved nodes "
              f"({100 * thick['fraction_unreliable']:.1f} %) where membrane theory is "
              f"unreliable: {thick['criterion']}")
    print(f"content hash  sha256 {meta['content_sha256']} (checked)")
    if meta.get("metadata_sha256"):
        print(f"metadata hash sha256 {meta['metadata_sha256']} (checked)")
    else:
        print(f"metadata hash none: a format-{meta['format_version']} file, whose description "
              "is not protected (the table command makes a new one)")
    return 0


def _default_role(path: str) -> str | None:
    """Say whether ``path`` is the default table every command uses, and whose."""
    from membrane_actuator.data_paths import default_table_origin, default_table_path
    origin = default_table_origin(path)
    in_use = os.path.realpath(default_table_path()) == os.path.realpath(path)
    if origin == "user":
        return ("yes: your own, set by table --as-default (delete this file to go back to "
                "the shipped table)")
    if origin == "shipped":
        return ("yes: the shipped table" if in_use else
                f"no: the shipped table, in place of which your own {default_table_path()} "
                "(table --as-default) is every command's default")
    return None
