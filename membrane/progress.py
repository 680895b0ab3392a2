"""Progress bars for long work.

Tqdm on stderr, shown only where a person watches (stderr a terminal) unless asked for or against.
"""
import shutil
import sys


def bar(total, unit: str, progress=None, desc: str | None = None, initial: int = 0):
    """Return a tqdm bar of total units; progress None.

    Only if stderr is a terminal. A terminal that reports no size (a fresh pseudo-terminal, a
    serial console) would get an invisible bar (tqdm hides bars beyond the last of zero rows):
    shutil falls back to 80 x 24.
    """
    from tqdm import tqdm
    if progress is None:
        progress = sys.stderr.isatty()
    size = shutil.get_terminal_size()
    return tqdm(total=total, unit=unit, desc=desc, disable=not progress, leave=False,
                initial=initial,
                ncols=size.columns, nrows=size.lines, file=sys.stderr)
