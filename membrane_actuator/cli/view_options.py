"""The pages of a run (membrane_actuator/view): the live page, and the one-page report.

``stream --view [HOST:]PORT [--view-token TOKEN]``; the check of ``replay --html`` and
``sweep --html``.
"""
import argparse
from typing import TYPE_CHECKING, Literal, Optional

from .errors import EXIT_DEVICE, EXIT_INTERNAL, EXIT_SIGINT, EXIT_USAGE, DeviceFault, UsageError
from .options import check_outputs, ends_with


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    """Add ``--view`` and ``--view-token`` to ``p``."""
    g = p.add_argument_group("the live view in a browser (docs/hardware.md)")
    g.add_argument("--view", metavar="[HOST:]PORT", nargs="?", const="",
                   help="serve a live page of the stream while it runs (a bare --view: "
                        "127.0.0.1:8050); any address but loopback needs the token printed "
                        "in the URL. The page's one action is vent now")
    g.add_argument("--view-token", metavar="TOKEN",
                   help="with --view: the token every request must carry (default: a new one "
                        "off loopback, none on it)")


if TYPE_CHECKING:
    from membrane_actuator.view.server import LiveView


class LiveViewing:
    """The live view of ``args`` (``view`` None without --view) for a ``with`` block.

    Set ``status`` to the exit status before the block ends; the page is told it and how
    the stream ended (a device fault's message and 1; vent now's or a signal's 130 or 143),
    then the server stops. Every option is checked on entry (UsageError).
    """

    def __init__(self, args: argparse.Namespace, title: str) -> None:
        self.args, self.title = args, title
        self.view: Optional["LiveView"] = None
        self.status = 0
        if args.view is None and args.view_token is not None:
            raise UsageError("--view-token is for the live view (--view [HOST:]PORT)")

    def __enter__(self) -> "LiveViewing":
        """Start serving (with --view); this."""
        if self.args.view is None:
            return self
        from membrane_actuator.view.server import LiveView, ViewError, parse_address
        try:
            host, port = parse_address(self.args.view)
            self.view = LiveView(host, port, token=self.args.view_token,
                                 title=self.title).start()
        except ViewError as exc:
            raise UsageError(str(exc)) from None
        return self

    def __exit__(self, kind, exc, tb) -> Literal[False]:
        """Tell the page the exit status and how it ended; stop serving."""
        if self.view is None:
            return False
        text = None
        if kind is None:
            status = self.status
        elif issubclass(kind, DeviceFault):
            status, text = EXIT_DEVICE, str(exc)
        elif issubclass(kind, UsageError):
            status, text = EXIT_USAGE, str(exc)
        elif issubclass(kind, KeyboardInterrupt):
            status = EXIT_SIGINT
        else:
            status = EXIT_INTERNAL
        self.view.finish(status, text)
        return False


def check_html(args: argparse.Namespace, *inputs) -> None:
    """Refuse an ``--html`` that is not a .html file or would overwrite an input."""
    if args.html:
        ends_with("--html", args.html, ".html")
        check_outputs([("--html", args.html, False)], inputs=tuple(i for i in inputs if i))
