"""membrane-actuator's application floor.

The command line (cli/), the figures the commands draw (plots/), runnable studies (studies/), the
tools that regenerate shipped data (regenerate/), and where the shipped and the user's data live
(data_paths.py).
"""
