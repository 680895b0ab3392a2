"""``sweep``: a campaign of replays on dask.distributed."""
import argparse
import os

from .errors import UsageError
from .options import check_outputs, integer

NAME = "sweep"
HELP = "run a campaign of replays (a grid x seeds, materials from a fit) on dask"
DESCRIPTION = ("Run every replay of a campaign (a base scene, a grid of scene keys, seeds, "
               "and optionally the plant's materials drawn from a fit's covariance) on "
               "dask.distributed: a LocalCluster of --workers processes, or the cluster of "
               "--scheduler. Each run's row is written to disk as it arrives; --resume "
               "computes only the missing runs. The result is DIR/runs.parquet, one row per "
               "run, and DIR/sweep.png. Needs the sweep extra (dask[distributed]).")
EXAMPLES = """
sweep campaign.toml --out out/campaign
sweep campaign.toml --out out/campaign --workers 2
sweep campaign.toml --out out/campaign --scheduler tcp://10.0.0.5:8786
sweep campaign.toml --out out/campaign --resume
"""
WORKERS = (1, 1024)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Add the command's options to ``p``."""
    p.add_argument("campaign", metavar="CAMPAIGN.toml", help="the campaign (docs/replay.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="the campaign's folder")
    p.add_argument("--html", metavar="FILE.html",
                   help="also write the campaign as one self-contained page: its rows, "
                        "figure, campaign and versions (opens offline, travels by mail)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing dask scheduler, e.g. tcp://127.0.0.1:8786 (default: a "
                        "LocalCluster)")
    p.add_argument("--workers", type=int, help="the LocalCluster's worker processes "
                                               "(default: the cores)")
    p.add_argument("--resume", action="store_true",
                   help="finish a campaign in --out: only the runs that have no row")
    p.add_argument("--table", default=None, help="the controller's table where the scene "
                                                 "names none (default: tables/default.parquet)")


def _campaign(args):
    from controller.array.campaign import ArrayCampaign, is_array_campaign
    from controller.errors import SceneError
    from controller.replay.campaign import Campaign
    from membrane.io import TEXT_LIMIT, read_limited
    from membrane_actuator.data_paths import default_table_path, find
    data = read_limited(args.campaign, TEXT_LIMIT, UsageError, "the campaign")
    text = data.decode("utf-8", errors="replace")
    try:
        if is_array_campaign(text):  # an array's replays (docs/arrays.md)
            if args.table is not None:
                raise UsageError("--table: an array's channels have their own tables (its "
                                 "profile's)")
            return ArrayCampaign(text, args.campaign, find=find, tables=_channel_tables)
        return Campaign(text, args.campaign, find=find, table=args.table or default_table_path())
    except SceneError as exc:
        raise UsageError(str(exc)) from None


def _channel_tables(array):
    """Each channel's table, made first where missing (in this process, before the runs)."""
    import sys

    from controller.errors import InvalidSetting
    from membrane_actuator.array_tables import channel_controllers
    try:
        return channel_controllers(array, log=lambda m: print(m, file=sys.stderr))[1]
    except InvalidSetting as exc:
        raise UsageError(f"the campaign's array: {exc}") from None


PARTS = {"scene": "its base scene", "tables": "its controller's table",
         "runs": "its grid, seeds or materials"}


def _check_folder(args, campaign):
    """Check the folder holds no campaign, or this one with --resume.

    Return the folder, checked to hold no campaign (or, with --resume, this one) before
    anything is written: the marker's path, and whether it exists.
    """
    import json
    marker = os.path.join(args.out, "campaign.json")
    if not os.path.exists(marker):
        if args.resume:
            raise UsageError(f"--resume: {args.out!r} holds no campaign to finish")
        return marker
    if not args.resume:
        raise UsageError(f"--out {args.out!r} holds a campaign: --resume to finish it, or "
                         "another --out")
    try:
        with open(marker) as fh:
            identity = json.load(fh)["identity"]
        if not isinstance(identity, dict):
            raise TypeError("an older campaign.json")
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise UsageError(f"--resume: {marker} is damaged ({type(exc).__name__}: {exc}); "
                         "another --out starts afresh") from None
    changed = [PARTS[k] for k in PARTS if identity.get(k) != campaign.identity[k]]
    if changed:
        raise UsageError(f"--resume: {args.out!r} holds another campaign: "
                         f"{' and '.join(changed)} differ")
    return marker


def _write_marker(marker, args, campaign) -> None:
    from membrane.io import atomic_write_json
    atomic_write_json(marker, {"identity": campaign.identity,
                               "campaign": os.path.abspath(args.campaign),
                               "scene": os.path.abspath(campaign.scene_path),
                               "runs": len(campaign.runs)}, indent=2)


def _check_scheduler(address):
    """Return a scheduler's address, checked in form before anything starts."""
    import re
    if address is None:
        return
    if not re.fullmatch(r"(?:(?:tcp|tls|ucx|ws|wss)://)?[\w.\-\[\]:]+:\d{1,5}", address):
        raise UsageError(f"--scheduler {address!r}: an address such as tcp://HOST:PORT (a dask "
                         "scheduler's, as dask scheduler prints it)")


def run(args: argparse.Namespace) -> int:
    """Run the command with the parsed ``args``; give its exit status."""
    from membrane_actuator.distributed import MissingExtra, need_dask
    try:
        need_dask()
    except MissingExtra as exc:
        raise UsageError(str(exc)) from None
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers is the LocalCluster's: with --scheduler the cluster has "
                         "its own")
    if args.workers is not None:
        integer(args, "workers", *WORKERS)
    _check_scheduler(args.scheduler)
    check_outputs([("--out", args.out, True)], inputs=(args.campaign,))
    from .view_options import check_html
    check_html(args, args.campaign)
    campaign = _campaign(args)
    marker = _check_folder(args, campaign)
    from membrane_actuator.distributed import ResultStore
    store = ResultStore(os.path.join(args.out, "runs"), create=False)
    done = store.done()
    pending = [r for r in campaign.runs if r.key not in done]
    if campaign.refused is not None:
        print(f"materials: {len(campaign.materials)} drawn from the fit, {campaign.refused} "
              "refused (not stable materials)")
    print(f"campaign {args.campaign}: {len(campaign.runs)} runs ({len(done)} done, "
          f"{len(pending)} to run)")
    if pending:
        _run(args, campaign, store, pending, marker)
    else:
        _write_marker(marker, args, campaign)
    frame = _collect(campaign, store)
    from membrane.io import atomic_write
    out = os.path.join(args.out, "runs.parquet")
    atomic_write(out, lambda tmp: frame.to_parquet(tmp, index=False), suffix=".parquet")
    from membrane_actuator.plots.sweep import sweep_figure
    figure = os.path.join(args.out, "sweep.png")
    sweep_figure(frame, list(campaign.vary), figure)
    print(f"wrote {out} ({len(frame)} rows), {figure}")
    if args.html:
        from membrane_actuator.view.report import table, write_page
        with open(figure, "rb") as fh:
            png = fh.read()
        varied = ", ".join(campaign.vary) or "the seeds only"
        write_page(args.html, f"sweep: {os.path.basename(args.campaign)}",
                   table(frame.to_dict("records"), caption="runs.parquet, a row a run"),
                   [("each figure against the varied keys (sweep.png)", png)],
                   [("The campaign", args.campaign)],
                   what=f"{len(frame)} runs, varying {varied}")
        print(f"wrote {args.html}")
    return 0


def _run(args, campaign, store, pending, marker):
    import sys

    from controller.replay.campaign import run_row as replay_row
    from membrane.progress import bar
    run_row = getattr(campaign, "run_row", replay_row)  # an array campaign's own
    from membrane_actuator.distributed import client, dashboard, run_keyed
    try:
        connected = client(args.scheduler, args.workers)
        c = connected.__enter__()
    except (OSError, TimeoutError, ValueError) as exc:
        raise UsageError(f"--scheduler {args.scheduler!r}: cannot reach it ({exc})") from None
    try:
        _write_marker(marker, args, campaign)  # the cluster is up: the campaign starts
        store.create()
        link = dashboard(c)
        where = args.scheduler or f"a LocalCluster of {len(c.scheduler_info()['workers'])} workers"
        print(f"on {where}" + (f"; dashboard {link}" if link else ""), flush=True)
        items = [(r.key, (r, campaign.scene(r), campaign.table(r))) for r in pending]
        done = len(campaign.runs) - len(pending)
        with bar(len(campaign.runs), "run", None, desc="runs", initial=done) as ticked:
            run_keyed(c, run_row, items, store, progress=ticked.update, what="replay")
        sys.stderr.flush()
    finally:
        connected.__exit__(*sys.exc_info())


def _collect(campaign, store):
    """runs.parquet's frame, in the campaign's order of runs.

    Each stored row read and checked to be its key's run (UsageError naming a file that is
    damaged, or holds another run's row).
    """
    import pandas as pd
    from membrane_actuator.distributed import DamagedResult
    rows = []
    for r in campaign.runs:
        try:
            row = store.get(r.key)
        except DamagedResult as exc:
            raise UsageError(f"{exc}: remove it, and --resume computes the run again") from None
        if not isinstance(row, dict) or row.get("run_key") != r.key:
            raise UsageError(f"{store.path(r.key)} holds another run's row (run_key "
                             f"{row.get('run_key') if isinstance(row, dict) else None!r}): "
                             "remove it, and --resume computes the run again")
        rows.append(row)
    return pd.DataFrame(rows)
