"""The upper rollers' loading plan of a DEM four-point bending run: a speed-up where the beam is linear and far
from its first bond break, Table 1's speed wherever bonds break.

Along the steps n of the loading (dt each): the speed ramps linearly from v to s v over the first `ramp_steps`,
stays at s v until `switch_step`, and is v from then on (in.loading's vplan: v(n) = v (1 + (s - 1) min(n/N_r, 1))
for n < N_s, v after). fix viscous keeps its gamma (the first mode's damping ratio): its drag on the beam
(gamma x speed) is s times larger in the fast part, a constant offset of the load there that leaves the slope of
the elastic fit alone; the fit ends before the switch (bending.analyse). The abrupt drop of the speed at the
switch sets the rollers' contacts ringing (at full scale still there at the first break:
bench/results_loading_plan.md). s = 1: the constant speed of Table 1 (no switch)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import params


@dataclass(frozen=True)
class LoadingPlan:
    """Roller speeds of one run: `vload` (m/s, Table 1's), `speedup` s, the steps of the speed-up ramp and of the
    switch to vload (multiples of the curve interval, so that runto failure's chunks land on the switch)."""
    vload: float
    speedup: float = 1.0
    ramp_steps: int = 0
    switch_step: int = 0

    @property
    def constant(self):
        return self.speedup == 1.0 or self.switch_step <= 0

    def speed(self, n):
        """The roller speed at step n (moving from n - 1 to n)."""
        if self.constant or n >= self.switch_step:
            return self.vload
        ramp = min(n / self.ramp_steps, 1.0) if self.ramp_steps > 0 else 1.0
        return self.vload * (1.0 + (self.speedup - 1.0) * ramp)

    def travel(self, n, dt):
        """Roller travel after n steps: sum_{k=1..n} v(k) dt, in closed form."""
        n = int(n)
        if self.constant:
            return self.vload * dt * n
        s, nr = self.speedup, self.ramp_steps
        m = min(n, self.switch_step - 1)         # steps of the fast part (k < switch_step)
        r = min(m, nr)                           # of them on the ramp: sum_{k<=r} (1 + (s - 1) k/nr)
        fast = (r + (s - 1.0) * r * (r + 1) / (2.0 * nr) if nr > 0 else 0.0) + s * (m - r)
        return self.vload * dt * (fast + (n - m))

    def steps_to(self, travel, dt):
        """The fewest steps whose travel reaches `travel`."""
        if self.constant:
            return int(math.ceil(travel / (self.vload * dt)))
        fast_end = self.travel(self.switch_step - 1, dt)
        if travel <= fast_end:
            lo, hi = 0, self.switch_step - 1
            while lo < hi:
                mid = (lo + hi) // 2
                lo, hi = (mid + 1, hi) if self.travel(mid, dt) < travel else (lo, mid)
            return lo
        return self.switch_step - 1 + int(math.ceil((travel - fast_end) / (self.vload * dt)))

    def record(self, dt):
        """What run.json keeps of the plan."""
        out = dict(vload=self.vload, speedup=self.speedup, ramp_steps=self.ramp_steps, switch_step=self.switch_step)
        if not self.constant:
            out["switch_travel"] = self.travel(self.switch_step, dt)
        return out

    def describe(self, dt):
        return (f"{self.speedup:g} x faster to {self.travel(self.switch_step, dt) * 1e6:.2f} um "
                f"(step {self.switch_step}, after a speed-up over {self.ramp_steps} steps), then "
                f"{self.vload * 1e3:g} mm/s")

    def deck_vars(self):
        """in.loading's variables of the plan."""
        return dict(vfactor=float(self.speedup), planramp=int(self.ramp_steps), planswitch=int(self.switch_step))


def constant_speed(vload):
    return LoadingPlan(vload=float(vload))


def plan_to_first_break(vload, dt, every, first_break_travel, speedup=params.PLAN_SPEEDUP,
                        switch=params.PLAN_SWITCH, ramp=params.PLAN_RAMP):
    """The plan that is at vload from `switch` x the static path's travel at its first bond break on, the steps
    rounded down to whole curve intervals (`every`); the speed-up over the first `ramp` of that travel. A beam
    without a first break (None) or a speed-up of 1 is loaded at constant speed."""
    if not first_break_travel or first_break_travel <= 0 or speedup <= 1.0:
        return constant_speed(vload)
    d_switch, d_ramp = switch * first_break_travel, ramp * switch * first_break_travel
    s = float(speedup)
    n_ramp = max(1, int(round(2.0 * d_ramp / ((1.0 + s) * vload * dt))))
    n_switch = n_ramp + int((d_switch - d_ramp) / (s * vload * dt))
    n_switch = (n_switch // every) * every
    if n_switch <= n_ramp:
        return constant_speed(vload)
    return LoadingPlan(vload=float(vload), speedup=s, ramp_steps=n_ramp, switch_step=int(n_switch))


def check_stop_fraction(fraction):
    """None (the whole travel) or a fraction of the peak load in (0, 1); else ValueError."""
    if fraction is not None and not 0 < fraction < 1:
        raise ValueError(f"stop_fraction (of the peak load, to stop after failure) must lie in (0, 1), "
                         f"got {fraction}")
