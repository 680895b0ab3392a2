"""The replay's simulated regulator as its own process.

``python -m controller.link.sim '{"effects": ["lag"], ...}'`` (SimSettings as JSON; the command
line's regulator-sim is the user's door).
"""
import json
import sys

from .serve import SimSettings, run

if __name__ == "__main__":
    sys.exit(run(SimSettings(**json.loads(sys.argv[1]))))
