"""A run as one page: ``replay --html`` and ``sweep --html``.

One HTML file that holds everything it shows: the figures as PNG images embedded in it
(data: URIs, drawn by the same matplotlib code as the PNG files beside it), the summary
as a table (and the whole summary.json folded below it), the inputs as their text (the
scene, the campaign, an array's profile and schedule), and the versions that made it.
It loads nothing: no script, no style sheet, no font, so it opens offline and by mail.
"""
from __future__ import annotations

import base64
import datetime
import html
import json
import math
import platform
import sys

INPUT_LINES = 400  # an input's text shown up to this many lines (a long schedule's head)


def versions() -> dict:
    """Give the versions that made a page: this package's, Python's and its libraries'."""
    from importlib import metadata

    from membrane import __version__
    out = {"membrane-actuator": __version__, "python": platform.python_version()}
    for name in ("numpy", "scipy", "numba", "pandas", "pyarrow", "matplotlib", "dask",
                 "distributed"):
        out[name] = _version(name, metadata)
    out["machine"] = f"{platform.system()} {platform.machine()}"
    return {k: v for k, v in out.items() if v}


def _version(name, metadata):
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def png_uri(data: bytes) -> str:
    """Give a PNG's bytes as a data: URI."""
    return "data:image/png;base64," + base64.b64encode(data).decode("ascii")


def _cell(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "NaN" if math.isnan(v) else f"{v:.4g}"
    return html.escape(str(v))


def table(rows: list[dict], caption: str = "") -> str:
    """Give ``rows`` (dicts, the first's keys the columns) as an HTML table."""
    if not rows:
        return "<p>(no rows)</p>"
    columns = list(rows[0])
    for r in rows[1:]:
        columns += [c for c in r if c not in columns]
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in columns)
    body = "\n".join("<tr>" + "".join(f"<td>{_cell(r.get(c))}</td>" for c in columns) + "</tr>"
                     for r in rows)
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table class='summary'>{cap}<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n" \
           "</tbody></table>"


def _input_text(path) -> str:
    with open(path, encoding="utf-8", errors="replace") as fh:
        lines = fh.readlines()
    more = len(lines) - INPUT_LINES
    text = "".join(lines[:INPUT_LINES])
    return text + (f"\n... ({more} more lines in the file)\n" if more > 0 else "")


STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5rem auto; max-width: 72rem; color: #222;
       padding: 0 1rem; }
h1 { font-size: 1.4rem; } h2 { font-size: 1.1rem; margin-top: 2rem; }
table.summary { border-collapse: collapse; font-variant-numeric: tabular-nums; }
table.summary td, table.summary th { border: 1px solid #ddd; padding: 0.2rem 0.6rem;
                                     text-align: right; }
table.summary th { background: #f4f4f4; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
pre { background: #f8f8f8; padding: 0.6rem; overflow-x: auto; font-size: 0.85rem; }
.meta td { padding: 0.1rem 1rem 0.1rem 0; } .meta td:first-child { color: #666; }
"""


def write_page(path, title: str, summary_html: str, figures, inputs, summary=None,
               what: str = "") -> None:
    """Write one self-contained page to ``path`` (atomically).

    Parameters
    ----------
    path : str or path
        The page (.html).
    title : str
        Its heading.
    summary_html : str
        The summary's table (:func:`table`).
    figures : list of (str, bytes)
        Each figure's caption and PNG bytes.
    inputs : list of (str, str)
        Each input's name and path (its text is shown).
    summary : dict, optional
        The whole summary, folded below the table as JSON.
    what : str
        A line under the heading.
    """
    from membrane.io import atomic_write
    made = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    meta = {"made": made, "command": " ".join(["membrane-actuator", *sys.argv[1:]])}
    meta.update(versions())
    parts = [f"<h1>{html.escape(title)}</h1>"]
    if what:
        parts.append(f"<p>{html.escape(what)}</p>")
    parts.append("<h2>Summary</h2>" + summary_html)
    if summary is not None:
        parts.append("<details><summary>the whole summary (summary.json)</summary><pre>"
                     + html.escape(json.dumps(summary, indent=2, default=str)) + "</pre>"
                     "</details>")
    if figures:
        parts.append("<h2>Figures</h2>")
        for caption, data in figures:
            parts.append(f"<figure><img alt='{html.escape(caption)}' src='{png_uri(data)}'>"
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    for name, p in inputs:
        parts.append(f"<h2>{html.escape(name)}</h2><p><code>{html.escape(str(p))}</code></p>"
                     f"<pre>{html.escape(_input_text(p))}</pre>")
    parts.append("<h2>Made with</h2><table class='meta'>" + "".join(
        f"<tr><td>{html.escape(k)}</td><td>{html.escape(str(v))}</td></tr>"
        for k, v in meta.items()) + "</table>")
    page = ("<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            "<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")

    def write(tmp) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(page)
    atomic_write(path, write, suffix=".html")


# ------------------------------------------------------------------ what each command shows
def replay_rows(summary: dict) -> list[dict]:
    """Give a scene replay's summary as rows: each target's stages, then all of it."""
    rows = []
    for t in summary["targets"]:
        for s in t["stages"]:
            rows.append({"target N": t["force_n"], "trial": s["trial"], "stage": s["stage"],
                         "mean error %": 100 * s["mean_rel_error"],
                         "max error %": 100 * s["max_rel_error"],
                         "p min kPa": s["pressure_min_pa"] / 1e3,
                         "p max kPa": s["pressure_max_pa"] / 1e3})
        rows.append({"target N": t["force_n"], "trial": "all", "stage": "all",
                     "mean error %": 100 * t["mean_rel_error"],
                     "max error %": 100 * t["max_rel_error"],
                     "hysteresis %": 100 * t["hysteresis"]})
    return rows


def array_rows(summary: dict) -> list[dict]:
    """Give an array replay's summary as rows, one a channel."""
    return [{"channel": name, **s} for name, s in summary["channels"].items()]
