"""The thesis's Active Ride Control (docs/model.md §6) re-stated in Python, from the scenario's
`arc` parameters: a Tustin filter on the load pressure's change, the lowering and raising
gains, the PD loop on the boom angle gated by period T and threshold X (figure 5.3), saturated
at the valve's command limit. Sensor noise is left out (its generator is the core's). Used to
close the FMU's loop from outside (tests/fmu/check.py), as a controller developer would."""

import math


def _first_order(kind, k, tau, ts):
    d = 2.0 * tau + ts
    if kind == "high_pass":
        return [2.0 * k / d, -2.0 * k / d, (2.0 * tau - ts) / d]
    return [k * ts / d, k * ts / d, (2.0 * tau - ts) / d]


class Arc:
    def __init__(self, arc, command_limit, first_pressure_load, first_boom_angle):
        ts = arc["sample_time"]
        self.f = _first_order(arc["filter"], arc["filter_gain"], arc["filter_tau"], ts)
        self.fx, self.fy = 0.0, 0.0  # settled on p_L - p_L(0) = 0
        self.d = _first_order("high_pass", 1.0, arc["derivative_tau"], ts)
        self.dx = first_boom_angle
        self.dy = (self.d[0] + self.d[1]) * first_boom_angle / (1.0 - self.d[2])
        self.lowering, self.raising = arc["lowering_gain"], arc["raising_gain"]
        self.kp, self.kd = arc["kp"], arc["kd"]
        self.p_l0 = first_pressure_load
        sp = arc.get("setpoint_deg")
        self.setpoint = math.radians(sp) if sp is not None else first_boom_angle
        self.limit = command_limit
        self.pd_enabled = arc["pd_enabled"]
        self.threshold = arc["threshold"]
        self.period_samples = float(math.floor(arc["period"] / ts + 0.5))  # rounds half away from 0
        self.counter, self.active = 0.0, 1.0

    def step(self, pressure_load, boom_angle):
        b0, b1, a1 = self.f
        x = pressure_load - self.p_l0
        raw = b0 * x + b1 * self.fx + a1 * self.fy
        self.fx, self.fy = x, raw
        filter_cmd = self.lowering * raw if raw > 0.0 else self.raising * raw
        c0, c1, c2 = self.d
        rate = c0 * boom_angle + c1 * self.dx + c2 * self.dy
        self.dx, self.dy = boom_angle, rate
        calm = not abs(filter_cmd) > self.threshold
        counter = self.counter + 1.0 if calm else 0.0
        on = calm and (self.active == 1.0 or counter > self.period_samples)
        if self.pd_enabled:
            self.counter, self.active = counter, 1.0 if on else 0.0
        else:
            on = False
        pd = self.kp * (boom_angle - self.setpoint) + self.kd * rate if on else 0.0
        return max(-self.limit, min(self.limit, filter_cmd + pd))
