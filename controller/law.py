"""Control laws: what pressure to command, from what a real controller sees.

A law is asked ``command(t, height_m, force_measured_n)`` once per tick with
the measured plate height and the measured force (NaN where no force sensor
is read) and returns the command in Pa, already through its setpoint chain.
Open loop is the only law today; a closed-loop one (feed-forward from the
table plus a correction on the measured force) is a class beside it.
"""


class OpenLoop:
    """p = chain(table(h_measured, F*), t): the paper's Experiment 2.

    controller: a ForceController (the inverse table's interpolant);
    chain: the SetpointChain every command passes (ceiling, device range,
    rate limit, resolution); force_n: the force to hold.
    """

    def __init__(self, controller, chain, force_n):
        self.controller = controller
        self.chain = chain
        self.force_n = float(force_n)

    def command(self, t, height_m, force_measured_n=float("nan")):
        return self.chain(self.controller.pressure(height_m, self.force_n), t)

    def reset(self):
        self.chain.reset()

    def limited(self):
        return self.chain.limited()
