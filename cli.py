#!/usr/bin/env python3
"""``python cli.py COMMAND ...`` from a checkout: the command line (membrane_actuator.cli)."""
from membrane_actuator.cli import command_line

if __name__ == "__main__":
    command_line()
