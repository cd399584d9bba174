"""What the diagnosis asks a simulator for: one `SimRequest` (a composition, a packing seed, one effect at one value,
the row's test), and the calling convention of a simulator (`simulate(request, campaign, *, want_curve=False,
want_bonds=False, cache_dir=None)` returning a point with .E, .strength, .curve, .bond_forces, .info).

A simulator says which convention it follows in `simulate.protocol`:
  2  simulate(request, campaign, *, want_curve, want_bonds, cache_dir)   (this package's simulator)
  1  simulate(cu, porosity, effect, value, seed, campaign, want_curve=False, want_bonds=False, cache_dir=None,
     measurement=None)                                                  (no attribute: the first convention)
`simulator(fn)` gives every simulator the current convention."""
from __future__ import annotations

import functools
from dataclasses import dataclass

PROTOCOL = 2
KNOWN_PROTOCOLS = (1, 2)


def _number(value, digits=None):
    """value as float (a tuple of floats for a pair), rounded to `digits` decimals when given."""
    if value is None:
        return None
    if isinstance(value, (tuple, list)):
        return tuple(_number(v, digits) for v in value)
    return float(value) if digits is None else round(float(value), digits)


class SimulationError(RuntimeError):
    """A simulation the simulator could not complete (e.g. a packing the rollers cannot load), its request named."""


@dataclass(frozen=True)
class SimRequest:
    """One simulation. effect None (or "none") with value None is the baseline; value is one number, or one per
    effect for a pair ("a+b", a twin's). measurement: the row's test as sorted (key, factor) pairs
    (simulate.check_measurement's keys), () for Table 1's test. Requests with equal key() are the same
    simulation: the key of the memo shared between diagnoses."""
    cu_vol_frac: float
    porosity: float
    effect: str | None = None
    value: float | tuple | None = None
    seed: int = 1
    measurement: tuple = ()

    def __post_init__(self):
        set_ = functools.partial(object.__setattr__, self)
        set_("cu_vol_frac", _number(self.cu_vol_frac))
        set_("porosity", _number(self.porosity))
        set_("seed", int(self.seed))
        if self.effect in (None, "none"):
            set_("effect", None)
            set_("value", None)
        else:
            set_("value", _number(self.value))
        m = self.measurement
        set_("measurement", tuple(sorted((str(k), float(v)) for k, v in (m.items() if isinstance(m, dict)
                                                                          else (m or ())))))

    def key(self):
        """The memo key: compositions to 1e-6, values to 1e-12 (the same simulation whatever float noise)."""
        return (_number(self.cu_vol_frac, 6), _number(self.porosity, 6), self.effect, _number(self.value, 12),
                self.seed, self.measurement or None)

    def measurement_dict(self):
        """The test as simulate's measurement= (None: Table 1's)."""
        return dict(self.measurement) or None

    def baseline(self):
        """The same composition, seed and test without the effect."""
        return SimRequest(self.cu_vol_frac, self.porosity, None, None, self.seed, self.measurement)

    def with_effect(self, effect, value):
        return SimRequest(self.cu_vol_frac, self.porosity, effect, value, self.seed, self.measurement)


def protocol_of(simulate):
    """The convention `simulate` declares (1 without a `protocol` attribute); an unknown one is an error."""
    version = getattr(simulate, "protocol", 1)
    if version not in KNOWN_PROTOCOLS:
        raise ValueError(f"simulator protocol {version!r} is not known (known: "
                         f"{', '.join(map(str, KNOWN_PROTOCOLS))})")
    return version


def simulator(simulate):
    """`simulate` in the current convention: itself when it declares protocol 2, else a wrapper that calls the
    first convention's positional form (keeping its `supports` and `check_measurement`)."""
    if simulate is None or protocol_of(simulate) == PROTOCOL:
        return simulate

    def by_request(request, campaign, *, want_curve=False, want_bonds=False, cache_dir=None):
        kw = {} if request.measurement == () else {"measurement": request.measurement_dict()}
        return simulate(request.cu_vol_frac, request.porosity, request.effect, request.value, request.seed,
                        campaign, want_curve=want_curve, want_bonds=want_bonds, cache_dir=cache_dir, **kw)
    for attr in ("supports", "check_measurement"):
        if hasattr(simulate, attr):
            setattr(by_request, attr, getattr(simulate, attr))
    by_request.protocol = PROTOCOL
    by_request.wrapped = simulate
    return by_request
