"""``python -m membrane_actuator COMMAND ...``: the command line."""
from .cli import command_line

command_line()
