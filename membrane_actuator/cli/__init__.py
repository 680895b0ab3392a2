"""The command line, one module a command.

The command line, one module a command (main.py builds the parser and maps how a command ends to
its exit status; options.py holds what they share).
"""
from .main import command_line, main

__all__ = ["command_line", "main"]
