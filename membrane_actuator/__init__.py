"""membrane-actuator's application floor: the command line (cli/), the
reports and figures (reports/), and where the shipped data live (shipped.py)."""
