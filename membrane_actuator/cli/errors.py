"""How the command line ends.

Exit statuses (the table in docs/cli.md) and the two exceptions a command raises for them.
"""

EXIT_OK = 0
EXIT_DEVICE = 1  # the regulator stopped answering properly (or a stream had to stop)
EXIT_NO_DESIGN = 4  # design: valid input, but no design meets it (not a device fault)
EXIT_USAGE = 2  # bad input: one line naming the value
EXIT_INTERNAL = 3  # a bug: one line, the traceback with --debug
EXIT_SIGINT = 130  # Ctrl-C (128 + SIGINT)
EXIT_SIGTERM = 143  # SIGTERM (128 + SIGTERM)


class UsageError(Exception):
    """Bad input at the command line: one line on stderr, exit status 2."""


class DeviceFault(Exception):
    """The regulator stopped answering properly: exit status 1."""
