"""``python -m membrane_actuator COMMAND ...``: the command line."""
import sys

from .cli import main

sys.exit(main())
