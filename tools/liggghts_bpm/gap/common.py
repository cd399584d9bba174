"""What the simulator (simulate.py) and its effects (effects.py) share: the campaign's base sample and the modulus
of a load-deflection curve. Below both, so that neither imports the other."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import backend


def base_path(campaign):
    p = Path(campaign.base)
    if not p.is_absolute() and not p.exists():
        p = backend.REPO_ROOT / p
    if not p.exists():
        raise FileNotFoundError(f"campaign base parameter file not found: {campaign.base}")
    return p


def machine_slope(deflection, F, fit=None):
    """Least-squares slope dF/dd over the linear part of a curve (fit_range of the DEM analysis; fit: its
    (lo, hi) fractions of the peak load, None: the DEM analysis' own)."""
    sel = backend.fit_range(np.asarray(F), *(fit or backend.FIT_WINDOW))
    if sel.sum() < 4:
        raise RuntimeError("load-deflection curve has fewer than 4 points in its linear range")
    return float(np.polyfit(np.asarray(deflection)[sel], np.asarray(F)[sel], 1)[0])


def modulus_from_curve(deflection, F, L, a, b, h):
    """Eq. (6), general four-point form, with the curve's fitted slope F/d."""
    return float(backend.modulus_from_load_points(machine_slope(deflection, F), 1.0, L, a, b, h))
