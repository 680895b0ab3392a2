#!/usr/bin/env python3
"""``python cli.py COMMAND ...`` from a checkout: the command line (membrane_actuator.cli)."""
import sys

from membrane_actuator.cli import main

if __name__ == "__main__":
    sys.exit(main())
