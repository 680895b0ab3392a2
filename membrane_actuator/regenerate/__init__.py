"""Tools that regenerate a file the package ships.

Tools that regenerate a file the package ships (run by a maintainer after a change to what the file
holds, never by a command): the default membrane's cold-start surface (``python -m
membrane_actuator.regenerate.cold_start_surface``).
"""
