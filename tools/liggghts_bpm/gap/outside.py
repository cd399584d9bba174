"""Effects the diagnosis does not know: for twins only (`gap twin`, `gap benchmark`), never in the library that
`diagnose` fits (effects.INFO). They test whether the diagnosis says "unexplained" or "partial" instead of naming a
library effect with confidence, and whether it finds two library effects present at once.

Each implementation has the signature of an effect (value, ctx) -> solve dict (effects.apply's), built from the
simulator's own pieces (the context's network and bend), so a twin with it is one more switchable extension of
the same simulator -- only the diagnosis cannot switch it.

  starved_bridges  p in [0, 1]: where two bonded copper particles are pressed into each other (the packing's
                   overlap deeper than STARVED_OVERLAP of the mean diameter), the polymer is squeezed out of the
                   bridge: its modulus E_b x (1 - p). The generator's packings overlap more at high Cu (median
                   2.4 % of d at 62 %, 5.5 % at 69 %), so high-Cu beams soften.
  plasticizer      q >= 0: the polymer's own modulus depends on how much of it there is (confinement, plasticizer
                   uptake): every bond E_b x (V_p/V_p,cal)^-q, V_p = 1 - Cu - porosity, V_p,cal the calibration
                   sample's. Less polymer, stiffer bonds; bond strength and geometry unchanged.
  pairs            "a+b" with value (v_a, v_b): two library effects switched on together in one simulation -- a
                   network effect's network handed to the second effect, or a measurement effect applied to the
                   first effect's solve.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import backend
from . import effects as fx
from .common import base_path


STARVED_OVERLAP = 0.05


def apply_starved_bridges(value, ctx):
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"starved_bridges: p = {value} must lie in [0, 1]")
    net = ctx.network()
    i, j = net.bonds[:, 0], net.bonds[:, 1]
    gap = np.linalg.norm(net.x[i] - net.x[j], axis=1) - net.r[i] - net.r[j]
    starved = gap < -STARVED_OVERLAP * 2 * np.mean(net.r)
    net = dataclasses.replace(net, E=np.where(starved, net.E * (1.0 - value), net.E))
    res = ctx.bend(net)
    res["effect_info"] = dict(starved_bonds_fraction=float(starved.mean()))
    return res


def apply_plasticizer(value, ctx):
    if value < 0:
        raise ValueError(f"plasticizer: q = {value} must be >= 0")
    ref = backend.load_params(base_path(ctx.campaign))
    vp_ref = 1.0 - float(ref["copper_vol_fraction"]) - float(ref.get("porosity", 0.05))
    vp = 1.0 - ctx.cu_vol_frac - ctx.porosity
    factor = (vp / vp_ref) ** (-value)
    net = ctx.network()
    net = dataclasses.replace(net, E=net.E * factor)
    res = ctx.bend(net)
    res["effect_info"] = dict(polymer_modulus_factor=float(factor))
    return res


IMPLEMENTATIONS = {"starved_bridges": apply_starved_bridges, "plasticizer": apply_plasticizer}
MAGNITUDES = {"starved_bridges": (0.5, 0.9), "plasticizer": (2.0, 4.0)}
NETWORK_EFFECTS = ("contacts", "pores", "coordination", "bridges")
PAIRS = ((("coordination", 3.0), ("compliance", 8e-4)), (("pores", 1.0), ("bridges", 2.0)),
         (("coordination", 3.0), ("bridges", 2.0)))


class _Capture(Exception):
    """Raised by the capturing bend: carries the network an effect built."""

    def __init__(self, net):
        super().__init__("network captured")
        self.net = net


def _network_of(effect, value, ctx):
    """The network a network effect builds (its bend intercepted)."""
    def capture(net):
        raise _Capture(net)
    try:
        fx.apply(effect, value, dataclasses.replace(ctx, bend=capture))
    except _Capture as c:
        return c.net
    raise RuntimeError(f"{effect}: no network built")


def apply_pair(names, values, ctx):
    """Two library effects in one simulation: the first network effect's network is the second's starting
    network; a measurement effect (viscoelastic, compliance, size) acts on the other effect's solve."""
    (a, b), (va, vb) = names, values
    if a not in NETWORK_EFFECTS and b in NETWORK_EFFECTS:
        (a, va), (b, vb) = (b, vb), (a, va)
    if b in NETWORK_EFFECTS:
        net_a = _network_of(a, float(va), ctx)
        res = fx.apply(b, float(vb), dataclasses.replace(ctx, network=lambda: dataclasses.replace(net_a)))
    else:
        first = fx.apply(a, float(va), ctx) if a in NETWORK_EFFECTS or a != b else ctx.baseline
        res = fx.apply(b, float(vb), dataclasses.replace(ctx, baseline=first))
    res.setdefault("effect_info", {})["pair"] = [a, b]
    return res


def implementation(effect):
    """The implementation of a twin-only effect name ("starved_bridges", "a+b"), or None for a library one."""
    if effect in IMPLEMENTATIONS:
        return IMPLEMENTATIONS[effect]
    if isinstance(effect, str) and "+" in effect:
        names = tuple(effect.split("+"))
        if len(names) != 2 or not all(n in fx.EFFECTS for n in names) or names[0] == names[1]:
            raise ValueError(f"a pair twin names two different library effects 'a+b', not {effect!r}")
        return PairEffect(names)
    return None


@dataclasses.dataclass(frozen=True)
class PairEffect:
    names: tuple

    def __call__(self, value, ctx):
        return apply_pair(self.names, tuple(value), ctx)
