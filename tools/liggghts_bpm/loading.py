"""The upper rollers' loading plan of a DEM four-point bending run: a speed-up where the beam is linear and far
from its first bond break, Table 1's speed wherever bonds break.

Along the steps n of the loading (dt each) the speed is v(n) = v (1 + (s - 1) w(n)) with
    w(n) = min(1, n / N_r, (N_s - n) / N_d)   for n < N_s,   w(n) = 0 from N_s on:
a linear speed-up over the first N_r steps, s v, a linear slow-down over the last N_d steps before the switch
N_s, then v (in.loading's vplan). The slow-down keeps the switch from setting the rollers' contacts ringing (an
abrupt drop from 5 v to v still rang at the first break on full-scale beams: bench/results_loading_plan.md).
fix viscous keeps its gamma, so its drag on the beam (gamma x speed) follows the speed; the upper rollers carry
it, the supports do not, and in a planned run the elastic fit is on the supports' reaction and ends where the
slow-down starts (bending.analyse). s = 1: the constant speed of Table 1 (no switch)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import params


def _ramp_sum(m, n):
    """sum_{k=1..m} k / n."""
    return m * (m + 1) / (2.0 * n)


@dataclass(frozen=True)
class LoadingPlan:
    """Roller speeds of one run: `vload` (m/s, Table 1's), `speedup` s, the steps of the speed-up ramp, of the
    slow-down ramp before the switch and of the switch to vload (multiples of the curve interval, so that
    runto failure's chunks land on the switch)."""
    vload: float
    speedup: float = 1.0
    ramp_steps: int = 0
    switch_step: int = 0
    decel_steps: int = 0
    switch_fraction: float | None = None   # the switch as a fraction of the first-break travel it was placed by

    def __post_init__(self):
        if not self.constant and self.ramp_steps + self.decel_steps > self.switch_step:
            raise ValueError(f"loading plan: the speed-up ({self.ramp_steps} steps) and the slow-down "
                             f"({self.decel_steps}) do not fit before the switch at step {self.switch_step}")

    @property
    def constant(self):
        return self.speedup == 1.0 or self.switch_step <= 0

    @property
    def decel_start(self):
        """The first step of the slow-down (the switch itself without one)."""
        return self.switch_step - self.decel_steps

    def weight(self, n):
        """w(n): the fraction of the speed-up at step n."""
        if self.constant or n >= self.switch_step:
            return 0.0
        w = 1.0
        if self.ramp_steps > 0:
            w = min(w, n / self.ramp_steps)
        if self.decel_steps > 0:
            w = min(w, (self.switch_step - n) / self.decel_steps)
        return w

    def speed(self, n):
        """The roller speed at step n (moving from n - 1 to n)."""
        return self.vload * (1.0 + (self.speedup - 1.0) * self.weight(n))

    def _weight_sum(self, m):
        """sum_{k=1..m} w(k) in closed form (m < switch_step)."""
        nr, nd, ns = self.ramp_steps, self.decel_steps, self.switch_step
        up = min(m, nr)
        total = _ramp_sum(up, nr) if nr > 0 else float(up)
        flat_end = ns - nd if nd > 0 else ns
        total += max(0, min(m, flat_end - 1) - up)          # the plateau, w = 1
        if nd > 0 and m >= flat_end:                        # the slow-down: w = (ns - k)/nd, k = flat_end..m
            total += (_ramp_sum(nd, nd) - _ramp_sum(ns - m - 1, nd))
        return total

    def travel(self, n, dt):
        """Roller travel after n steps: sum_{k=1..n} v(k) dt, in closed form."""
        n = int(n)
        if self.constant:
            return self.vload * dt * n
        m = min(n, self.switch_step - 1)         # steps of the fast part (k < switch_step)
        return self.vload * dt * (n + (self.speedup - 1.0) * self._weight_sum(m))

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
        out = dict(vload=self.vload, speedup=self.speedup, ramp_steps=self.ramp_steps, switch_step=self.switch_step,
                   decel_steps=self.decel_steps)
        if not self.constant:
            out["switch_travel"] = self.travel(self.switch_step, dt)
            out["decel_travel"] = self.travel(self.decel_start, dt)
            if self.switch_fraction is not None:
                out["switch_fraction"] = self.switch_fraction
        return out

    def describe(self, dt):
        return (f"{self.speedup:g} x faster to {self.travel(self.switch_step, dt) * 1e6:.2f} um "
                f"(step {self.switch_step}, a speed-up over {self.ramp_steps} steps, a slow-down over the last "
                f"{self.decel_steps}), then {self.vload * 1e3:g} mm/s")

    def deck_vars(self):
        """in.loading's variables of the plan (a ramp of 0 steps is one step: the deck divides by it)."""
        return dict(vfactor=float(self.speedup), planramp=max(int(self.ramp_steps), 1),
                    planswitch=int(self.switch_step), plandecel=max(int(self.decel_steps), 1))


def constant_speed(vload):
    return LoadingPlan(vload=float(vload))


def plan_to_first_break(vload, dt, every, first_break_travel, speedup=params.PLAN_SPEEDUP,
                        switch=params.PLAN_SWITCH, ramp=params.PLAN_RAMP, decel=params.PLAN_DECEL):
    """The plan that is at vload from `switch` x the static path's travel at its first bond break on, the steps
    rounded down to whole curve intervals (`every`); the speed-up over the first `ramp` of that travel, the
    slow-down over its last `decel`. A beam without a first break (None) or a speed-up of 1 is loaded at
    constant speed."""
    if not first_break_travel or first_break_travel <= 0 or speedup <= 1.0:
        return constant_speed(vload)
    d_switch = switch * first_break_travel
    d_ramp, d_decel = ramp * d_switch, decel * d_switch
    s = float(speedup)
    # a linear ramp between v and s v covers (1 + s)/2 v dt per step
    n_ramp = max(1, int(round(2.0 * d_ramp / ((1.0 + s) * vload * dt))))
    n_decel = int(round(2.0 * d_decel / ((1.0 + s) * vload * dt)))
    n_switch = n_ramp + n_decel + int((d_switch - d_ramp - d_decel) / (s * vload * dt))
    n_switch = (n_switch // every) * every
    if n_switch <= n_ramp + n_decel:
        return constant_speed(vload)
    return LoadingPlan(vload=float(vload), speedup=s, ramp_steps=n_ramp, switch_step=int(n_switch),
                       decel_steps=n_decel, switch_fraction=float(switch))


def check_stop_fraction(fraction):
    """None (the whole travel) or a fraction of the peak load in (0, 1); else ValueError."""
    if fraction is not None and not 0 < fraction < 1:
        raise ValueError(f"stop_fraction (of the peak load, to stop after failure) must lie in (0, 1), "
                         f"got {fraction}")
