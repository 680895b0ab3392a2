"""Pages of a run in a browser: the live view of a stream and the one-page report of a run.

server.py serves ``stream --view`` (live.html); report.py writes ``replay --html`` and
``sweep --html``. Everything a page loads ships with the package.
"""
