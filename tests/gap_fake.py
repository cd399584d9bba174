"""An analytic fake simulator with the interface of liggghts_bpm.gap.simulate, for testing the inference alone.

E(cu, effect, p, seed) = 5 GPa exp(8 (cu - 0.655)) * factor(effect, p, cu) * (1 + 2 % seed noise):
  trend       ln factor = p (cu - 0.655)            (a linear trend in ln E: identifiable)
  trend_twin  ln factor = 2 p (cu - 0.655)          (the same shape as trend: indistinguishable from it)
  curve       ln factor = p (100 (cu - 0.655)^2 - 0.5) (curvature: identifiable and distinct)
  level       factor = (1 + p)^-(1 + (cu - 0.655)/2) (nearly uniform: calibration absorbs all but a change of
                                                    shape far below the band)
Outside the library (the twin maker's only, never in INFOS, so the diagnosis cannot name them):
  softening   ln factor = -p (cu - 0.655)           (E falls with Cu: a sign no library effect has)
  step        ln factor = p tanh((cu - 0.66)/0.004) (a jump between 65.5 and 67 %: percolation-like)
"""
import math
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np


@dataclass(frozen=True)
class FakeInfo:
    name: str
    parameter: str
    unit: str
    baseline_value: float
    grid: tuple
    twin_magnitudes: tuple
    scales_uniformly: bool
    separating_measurement: str
    description: str = ""


INFOS = {
    "trend": FakeInfo("trend", "k_trend", "1", 0.0, (0.0, 5.0, 10.0, 20.0), (12.0, 18.0), False, "second span"),
    "trend_twin": FakeInfo("trend_twin", "k2", "1", 0.0, (0.0, 2.5, 5.0, 10.0), (4.0, 8.0), False, "strength"),
    "curve": FakeInfo("curve", "k_curve", "1", 0.0, (0.0, 1.0, 2.0, 4.0), (1.5, 3.0), False, "curves"),
    "level": FakeInfo("level", "c", "1", 0.0, (0.0, 0.2, 0.5), (0.3, 0.5), True, "second loading rate"),
}
X0 = 0.655
CUS = (0.62, 0.64, 0.655, 0.67, 0.69)


OUTSIDE = {"softening": (8.0, 15.0), "step": (0.06, 0.2)}
PAIRS = ((("curve", 2.0), ("trend", 12.0)),)


def ln_factor(cu, effect, p):
    x = cu - X0
    if effect is None or p is None:
        return 0.0
    return {"trend": lambda: p * x, "trend_twin": lambda: 2 * p * x,
            "curve": lambda: p * (100 * x * x - 0.5), "level": lambda: -math.log1p(p) * (1 + 0.5 * x),
            "softening": lambda: -p * x, "step": lambda: p * math.tanh((cu - 0.66) / 0.004)}[effect]()


def noise(cu, seed, cv):
    rng = np.random.default_rng([int(round(cu * 1e4)), int(seed), 7])
    return 1.0 + cv * rng.standard_normal()


def fake_curve(E, effect, value, seed, cu):
    """Force-deflection curve: linear with a small packing-dependent toe; `level` softens it before the peak
    (F = k d (1 - c d / d_max), c = value / 2: the curve evidence of the absorbed effect)."""
    d = np.linspace(0.0, 5e-6, 31)
    toe = 1e-7 * (1 + 0.3 * (noise(cu, seed + 200, 1.0) - 1))
    c = 0.5 * value if effect == "level" and value else 0.0
    F = np.maximum(d - toe, 0) * E * 2e-6 * (1 - c * d / d[-1])
    return d, F


def fake_point(cu, effect, value, seed, seed_cv=0.02, strength=True, want_curve=False):
    E = 5e9 * math.exp(8 * (cu - X0) + ln_factor(cu, effect, value)) * noise(cu, seed, seed_cv)
    S = 6e7 * (1 + 2 * (cu - X0)) * noise(cu, seed + 100, seed_cv) if strength else None
    curve = fake_curve(E, effect, value, seed, cu) if want_curve else None
    return SimpleNamespace(E=E, strength=S, curve=curve, bond_forces=None, info={})


def make_fake(seed_cv=0.02, strength=True):
    def simulate(request, campaign, *, want_curve=False, want_bonds=False, cache_dir=None):
        return fake_point(request.cu_vol_frac, request.effect, request.value, request.seed, seed_cv, strength,
                          want_curve)
    # the calling convention (liggghts_bpm.gap.protocol); what it does beyond E (liggghts_bpm.gap.inference.supports):
    # curves, and a second test (which leaves E as it is); no per-bond forces
    simulate.protocol = 2
    simulate.supports = frozenset({"curve", "measurement"})
    return simulate


def make_positional_fake(seed_cv=0.02, strength=True):
    """The same fake in the first calling convention (positional, no `protocol` attribute)."""
    def simulate(cu, porosity, effect, value, seed, campaign, want_curve=False, want_bonds=False, cache_dir=None,
                 measurement=None):
        return fake_point(cu, effect, value, seed, seed_cv, strength, want_curve)
    simulate.supports = frozenset({"curve", "measurement"})
    return simulate


def fake_experiment(effects, seed, level=1.3, cv=0.05, n=4, cus=CUS, seed_cv=0.02, curves=False):
    """effects: list of (name, value) switched on together; each specimen its own packing seed."""
    from liggghts_bpm.gap.data import Composition, Curve, Experiment
    rng = np.random.default_rng(seed)
    comps = []
    for row, cu in enumerate(cus, start=2):
        Es, Ss = [], []
        for j in range(n):
            p = fake_point(cu, None, None, 1000 + 50 * seed + j, seed_cv)
            f = math.exp(sum(ln_factor(cu, e, v) for e, v in effects))
            Es.append(p.E * f * level * (1 + cv * rng.standard_normal()))
            Ss.append(p.strength * 1.1 * (1 + cv * rng.standard_normal()))
        curve = None
        if curves:
            lev = dict(effects).get("level")
            dd, ff = fake_curve(Es[0], "level" if lev else None, lev, 1000 + 50 * seed, cu)
            curve = Curve(path=Path("c.csv"), deflection=tuple(dd), force=tuple(ff))
        comps.append(Composition(row=row, cu_vol_frac=cu, porosity=0.05, E=float(np.mean(Es)),
                                 E_std=float(np.std(Es, ddof=1)), n=n, strength=float(np.mean(Ss)),
                                 strength_std=float(np.std(Ss, ddof=1)), curve=curve))
    return Experiment(path=Path("fake.csv"), compositions=tuple(comps))


def write_csv(experiment, path):
    path = Path(path)
    curves = any(c.curve is not None for c in experiment.compositions)
    lines = ["cu_vol_frac,porosity,E_GPa,E_std_GPa,n,strength_MPa,strength_std_MPa" + (",curve_file" if curves else "")]
    for k, c in enumerate(experiment.compositions):
        line = (f"{c.cu_vol_frac},{c.porosity},{c.E / 1e9:.6g},{c.E_std / 1e9:.6g},{c.n},"
                f"{c.strength / 1e6:.6g},{c.strength_std / 1e6:.6g}")
        if c.curve is not None:
            name = f"{path.stem}_curve_{k + 1}.csv"
            (path.parent / name).write_text("deflection_m,force_N\n" + "".join(
                f"{d:.6e},{f:.6e}\n" for d, f in zip(c.curve.deflection, c.curve.force)))
            line += "," + name
        lines.append(line)
    path.write_text("\n".join(lines) + "\n")


def make_twin(campaign, effect, magnitude, seed, out_csv, options=None):
    """The fake's twin writer (same signature as liggghts_bpm.gap.twin.make_twin; the options do not matter
    here): effect None, a library or outside effect, or "a+b" with magnitude (m_a, m_b)."""
    cv = 0.03 + 0.05 * np.random.default_rng(seed + 7).random()
    if effect is None:
        effects = []
    elif "+" in effect:
        effects = list(zip(effect.split("+"), magnitude))
    else:
        effects = [(effect, magnitude)]
    write_csv(fake_experiment(effects, seed, cv=cv, level=0.5 + np.random.default_rng(seed).random()), out_csv)
    # the answers (never beside the CSV): the effect's noise-free change of ln E at each composition
    return dict(effect=effect, magnitude=magnitude,
                effect_log_change=[sum(ln_factor(cu, e, v) for e, v in effects) for cu in CUS])


make_twin.OUTSIDE_EFFECTS = OUTSIDE
make_twin.PAIR_TWINS = PAIRS


# the interface of `tools/bpm gap benchmark --simulator tests/gap_fake.py`
simulate = make_fake()

