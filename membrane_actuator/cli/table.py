"""``table``: a dense lookup table of solved nodes, written as Parquet."""
import argparse
import os
import sys

from .errors import UsageError
from .options import (add_membrane_options, add_renamed, check_outputs, flag, membrane_from_args,
                      number)

NAME = "table"
HELP = "generate a dense lookup table (Parquet)"
DESCRIPTION = ("Solve every node of a rectangular grid. --kind inverse (the default): (h0, F) "
               "-> p0 over heights 0..--h-max-mm and forces 0..--f-max-n, the controller's "
               "table; --kind forward: (p0, F) -> h0 over pressures 0..--p-max-kpa. Written to "
               "the working folder unless --out names a file; it becomes the default table of "
               "every command only with --as-default (the shipped table stays untouched). "
               "Killed, it resumes from its checkpoint folder with --resume.")
EXAMPLES = """
table
table --h-count 51 --f-count 41 --out coarse.parquet
table --material gent:mu=16000,jm=40 --as-default
table --kind forward --p-max-kpa 12 --out forward.parquet
table --material yeoh:c1=13871.8,c2=-1132.6,c3=125.8 --out yeoh.parquet
"""
# per kind: (option of the largest value, its default, generate's keyword, to SI),
# (option of the node count, its default)
GRIDS = {"inverse": (("h_max_mm", 20.0, "h_max", 1e-3), ("h_count", 201)),
         "forward": (("p_max_kpa", 15.0, "p_max", 1e3), ("p_count", 151))}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("--kind", choices=tuple(GRIDS), default="inverse",
                   help="inverse (h0, F) -> p0 or forward (p0, F) -> h0")
    p.add_argument("--h-max-mm", type=float, default=None,
                   help="inverse: largest height (default: 20)")
    p.add_argument("--h-count", type=int, default=None, help="inverse: heights (default: 201)")
    p.add_argument("--p-max-kpa", type=float, default=None,
                   help="forward: largest pressure (default: 15)")
    p.add_argument("--p-count", type=int, default=None, help="forward: pressures (default: 151)")
    p.add_argument("--f-max-n", type=float, default=4.0, help="largest force")
    p.add_argument("--f-count", type=int, default=161, help="forces")
    p.add_argument("--f-grading", choices=("quadratic", "uniform"), default="quadratic",
                   help="force nodes: quadratic, F_k = F_max (k/(n-1))^2, dense towards 0, or "
                        "uniform")
    p.add_argument("--allow-large", action="store_true",
                   help="allow more than 20 million nodes (memory is still checked)")
    p.add_argument("--out", metavar="FILE",
                   help="output (default: inverse.parquet or forward.parquet in the working "
                        "folder; never a shipped file)")
    p.add_argument("--as-default", action="store_true",
                   help="make this inverse table every command's default: written to the "
                        "user's data folder (table-info default shows it; delete the file to "
                        "go back to the shipped table)")
    p.add_argument("--nondim", action="store_true",
                   help="store P = p r0/(2 h C1), F/(2 h C1 r0), h0/r0 (one C2/C1 serves all)")
    p.add_argument("--threads", type=int, default=None, help="threads (default: all cores)")
    add_renamed(p, "--workers", "--threads", type=int)  # (sweep's --workers are processes)
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint folder")
    p.add_argument("--checkpoint", metavar="DIR",
                   help="checkpoint folder (default: the output's path + .chunks)")
    p.add_argument("--chunk-columns", type=int, default=8, help="force columns per chunk")
    add_membrane_options(p)


def grid_from_args(args: argparse.Namespace):
    """Return the grid keywords of tables.generate, the other kind's options refused."""
    other = "forward" if args.kind == "inverse" else "inverse"
    for name, *_ in GRIDS[other]:
        if getattr(args, name) is not None:
            raise UsageError(f"{flag(name)} applies to --kind {other} tables, not --kind "
                             f"{args.kind}")
    (top, top_default, keyword, to_si), (count, count_default) = GRIDS[args.kind]
    for name, default in ((top, top_default), (count, count_default)):
        if getattr(args, name) is None:
            setattr(args, name, default)
    for name in (count, "f_count"):
        if getattr(args, name) < 2:
            raise UsageError(f"{flag(name)} {getattr(args, name)}: need at least 2 nodes")
    grid = {keyword: number(args, top, positive=True) * to_si, count: getattr(args, count)}
    grid.update(f_max=number(args, "f_max_n", positive=True), f_count=args.f_count,
                f_grading=args.f_grading)
    return grid, args.f_count * getattr(args, count)


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane import tables
    m = membrane_from_args(args)
    grid, nodes = grid_from_args(args)
    if nodes > tables.NODES_MAX and not args.allow_large:
        from membrane.limits import duration
        raise UsageError(f"{nodes} nodes: above the {tables.NODES_MAX} a table may have without "
                         f"--allow-large (about {duration(nodes * 40e-6 / 2)} on 2 cores)")
    if args.threads is not None and args.threads < 1:
        raise UsageError(f"--threads {args.threads}: must be >= 1")
    if args.chunk_columns < 1:
        raise UsageError(f"--chunk-columns {args.chunk_columns}: must be >= 1")
    out = _output(args)
    if not out.endswith(".parquet"):
        raise UsageError(f"--out {out!r}: the table file must end in .parquet")
    checkpoint = args.checkpoint or out + ".chunks"
    if args.resume and not os.path.isdir(checkpoint):
        raise UsageError(f"--resume: no checkpoint folder {checkpoint!r} to resume from")
    check_outputs([("--out", out, False), ("--checkpoint", checkpoint, True)])
    notes: list[str] = []
    frame, spec, seconds, reused = tables.generate(
        m, kind=args.kind, nondim=args.nondim, workers=args.threads, checkpoint=checkpoint,
        resume=args.resume, chunk_columns=args.chunk_columns, notes=notes, protect=(out,),
        **grid)
    meta = tables.write_table(frame, spec, out, seconds)
    tables.remove_checkpoint(checkpoint)
    for note in notes:
        print(f"{args.prog_name}: note: {note}", file=sys.stderr)
    counts = ", ".join(f"{k} {v}" for k, v in meta["status_counts"].items())
    resumed = f"; resumed {reused} finished chunks" if args.resume else ""
    print(f"wrote {out}: {meta['rows']} nodes ({counts}) in {seconds:.2f} s{resumed}")
    if args.as_default:
        print(f"{args.prog_name}: it is now the default table of every command (table-info "
              f"default); delete {out} to go back to the shipped one", file=sys.stderr)
    return 0


def _output(args: argparse.Namespace) -> str:
    """Where the table goes: --out, the user's default (--as-default) or the working folder.

    A shipped file is never written, in a checkout or an installation.
    """
    from membrane_actuator import data_paths
    if args.as_default:
        if args.out:
            raise UsageError(f"--as-default with --out {args.out!r}: the default table goes to "
                             f"{data_paths.user_default_table()}; give one or the other")
        if args.kind != "inverse" or args.nondim:
            raise UsageError("--as-default: the default table is the controller's dimensional "
                             "inverse table (not --kind forward or --nondim)")
        return data_paths.user_default_table()
    return args.out or f"{args.kind}{'-nondim' if args.nondim else ''}.parquet"
