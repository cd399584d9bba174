"""The elastic fit of a load-deflection curve (beam_theory.curve_moduli, bending.last_intact_row): it ends at
the first bond break, so that a break below 60 % of the peak load does not lower the modulus."""
import numpy as np
import pytest

from liggghts_bpm import beam_theory, bending

ROWS = dict(sup1=0.0, sup2=4.0, load1=1.0, load2=3.0)
K = 5.0e3          # N/m before the break


def broken_curve(d_break, soft=0.7):
    """Load rows deflect by d; stiffness K up to d_break, then soft K (a bond broke: the load drops), to a
    peak at the end. Every deflection column moves with d, so each modulus is a fixed multiple of the slope."""
    d = np.linspace(0.0, 20e-6, 401)
    F = np.where(d < d_break, K * d, soft * K * d)
    broken = np.where(d < d_break, 0, 1)
    zero = np.zeros_like(d)
    c = dict(droll=d, F=F, zl=zero, zu=-d, zm=-1.2 * d, zs1=-d, zs2=-1.1 * d, zs3=-d)
    return c, broken


def test_fit_stops_at_the_first_break():
    # first break at 8 um: 0.57 of the peak (0.7 K 20 um), inside the 15-60 % window
    c, broken = broken_curve(8e-6)
    k_end = bending.last_intact_row(broken)
    assert c["droll"][k_end] < 8e-6 <= c["droll"][k_end + 1]
    m = beam_theory.curve_moduli(c, ROWS, ROWS, 1e-3, 1e-3, k_end=k_end)
    assert m["slope_beam"] == pytest.approx(K, rel=1e-9) and not m["fit_past_break"]
    # without the stop the window reaches past the break and the slope (so E) comes out low
    old = beam_theory.curve_moduli(c, ROWS, ROWS, 1e-3, 1e-3)
    assert old["slope_beam"] < 0.99 * K
    assert m["E_beam"] / old["E_beam"] == pytest.approx(K / old["slope_beam"], rel=1e-9)


def test_a_late_break_changes_nothing_and_an_early_one_is_flagged():
    c, broken = broken_curve(16e-6)        # the load before the break is the peak: the window ends before it
    same = beam_theory.curve_moduli(c, ROWS, ROWS, 1e-3, 1e-3, k_end=bending.last_intact_row(broken))
    assert same["slope_beam"] == pytest.approx(K, rel=1e-9)
    assert bending.last_intact_row(np.zeros(10)) is None
    c, broken = broken_curve(0.4e-6)       # a break before 15 % of the peak: no intact window to fit
    m = beam_theory.curve_moduli(c, ROWS, ROWS, 1e-3, 1e-3, k_end=bending.last_intact_row(broken))
    assert m["fit_past_break"]
