#!/usr/bin/env python3
"""``python cli.py COMMAND ...`` from a checkout: the command line (membrane_actuator.cli)."""
from membrane_actuator.cli import command_line, main  # noqa: F401 (main: for `import cli`)

if __name__ == "__main__":
    command_line()
