"""The loading plan (liggghts_bpm.loading): its travel is the sum of its speeds, step by step (the deck moves the
rollers with v(n) from step n - 1 to n); the fewest steps to a travel; the switch on a curve point and at the
asked fraction of the first-break travel; a speed-up of 1 is the constant speed of Table 1."""
import math

import numpy as np
import pytest

from liggghts_bpm import loading, mainjob
from liggghts_bpm.bending import BendingOptions, loading_steps
from liggghts_bpm.model import Loading

DT, V = 1.3e-8, 0.01


def test_travel_is_the_sum_of_the_speeds():
    p = loading.LoadingPlan(vload=V, speedup=4.0, ramp_steps=700, switch_step=3000)
    n = np.arange(1, 5001)
    cumulative = np.cumsum([p.speed(k) * DT for k in n])
    for k in (1, 2, 699, 700, 701, 2999, 3000, 3001, 5000):
        assert p.travel(k, DT) == pytest.approx(cumulative[k - 1], rel=1e-12)
    assert p.speed(1) == pytest.approx(V * (1 + 3.0 / 700)) and p.speed(700) == pytest.approx(4 * V)
    assert p.speed(2999) == pytest.approx(4 * V) and p.speed(3000) == V


def test_travel_with_a_slow_down_is_the_sum_of_the_speeds():
    p = loading.LoadingPlan(vload=V, speedup=4.5, ramp_steps=600, switch_step=3000, decel_steps=450)
    n = np.arange(1, 4001)
    cumulative = np.cumsum([p.speed(k) * DT for k in n])
    for k in (1, 599, 600, 601, 2549, 2550, 2551, 2998, 2999, 3000, 3001, 4000):
        assert p.travel(k, DT) == pytest.approx(cumulative[k - 1], rel=1e-12)
    # the speed falls linearly from 4.5 v at the slow-down's start to v at the switch, with no jump
    assert p.decel_start == 2550 and p.speed(2550) == pytest.approx(4.5 * V)
    assert p.speed(2775) == pytest.approx(V * (1 + 3.5 * 225 / 450))
    assert p.speed(2999) == pytest.approx(V * (1 + 3.5 / 450)) and p.speed(3000) == V
    steps = np.diff([p.speed(k) for k in range(1, 3200)])
    assert np.abs(steps).max() <= 3.5 * V / 450 * (1 + 1e-9)


def test_a_plan_whose_ramps_overlap_is_refused():
    with pytest.raises(ValueError, match="do not fit before the switch"):
        loading.LoadingPlan(vload=V, speedup=3.0, ramp_steps=600, switch_step=1000, decel_steps=500)


def test_steps_to_a_travel_are_the_fewest():
    p = loading.LoadingPlan(vload=V, speedup=5.0, ramp_steps=400, switch_step=2000)
    for travel in (1e-9, 3e-7, p.travel(1999, DT), p.travel(1999, DT) * 1.0001, 2e-6, 5e-6):
        n = p.steps_to(travel, DT)
        assert p.travel(n, DT) >= travel * (1 - 1e-12) and p.travel(n - 1, DT) < travel


def test_plan_to_first_break():
    d1, every = 40e-6, 1500
    p = loading.plan_to_first_break(V, DT, every, d1, speedup=5.0, switch=0.9, ramp=0.2, decel=0.15)
    assert p.switch_step % every == 0
    # the slow-down covers 0.15 of the fast travel (to the switch's rounding)
    slow = p.travel(p.switch_step, DT) - p.travel(p.decel_start, DT)
    assert slow == pytest.approx(0.15 * 0.9 * d1, rel=2e-3)
    # the switch lies within one curve interval of fast travel below 0.9 d1
    assert 0.9 * d1 - 5 * V * DT * every <= p.travel(p.switch_step, DT) <= 0.9 * d1 * (1 + 1e-9)
    assert p.travel(p.ramp_steps, DT) == pytest.approx(0.2 * 0.9 * d1, rel=1e-3)
    # far fewer steps than at constant speed to a travel past the first break
    const = loading.constant_speed(V)
    assert const.steps_to(60e-6, DT) == math.ceil(60e-6 / (V * DT))
    saved = const.steps_to(60e-6, DT) - p.steps_to(60e-6, DT)
    assert saved == pytest.approx((0.9 * d1) / (V * DT) * (1 - 1 / 5.0), rel=0.12)


def test_no_plan_without_a_first_break_or_speedup():
    assert loading.plan_to_first_break(V, DT, 100, None).constant
    assert loading.plan_to_first_break(V, DT, 100, 40e-6, speedup=1.0).constant
    c = loading.constant_speed(V)
    assert c.travel(1234, DT) == V * DT * 1234 and c.deck_vars()["vfactor"] == 1.0


@pytest.mark.parametrize("fraction", [0.0, -0.5, 1.2, float("nan")])
def test_switch_outside_the_first_break_travel_is_refused(fraction):
    with pytest.raises(ValueError, match="switch must be a fraction in \\(0, 1\\]"):
        mainjob.plan_switch(fraction)
    assert mainjob.plan_switch(0.7) == 0.7


@pytest.mark.parametrize("switch", [0.5, 0.9])
def test_the_run_switches_where_asked(switch):
    """bending.loading_steps (the deck's plan from BendingOptions) puts the switch at plan_switch x the first-break
    travel, rounded down to a curve point."""
    d1 = 40e-6
    o = BendingOptions(data="beam.data", out="out", speedup=4.0, first_break_travel=d1, plan_switch=switch)
    plan, nsteps, every = loading_steps(Loading(), o, V, DT, 60e-6)
    assert plan.speedup == 4.0 and plan.switch_step % every == 0
    assert switch * d1 - plan.speedup * V * DT * every <= plan.travel(plan.switch_step, DT) <= switch * d1
    assert plan.travel(nsteps, DT) >= 60e-6 > plan.travel(nsteps - 1, DT)
