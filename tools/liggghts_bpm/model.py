"""What travels together through a bending analysis, as frozen value objects: the beam (particles,
bonds, its bending geometry), the rollers, the loading, a breakable bond network, and the option
groups of the static solver and of the strength path. Defaults come from liggghts_bpm.params."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import params
from .params import COPPER, STEEL, TABLE1, BeamGeometry, Material


@dataclass(frozen=True, eq=False)
class Beam:
    """A bonded packing: centres (N, 3), radii (N,), bond pairs (M, 2); the bending geometry it
    carries (None: none known); densities and box for a LIGGGHTS data file (None: not read)."""
    positions: np.ndarray
    radii: np.ndarray
    bonds: np.ndarray
    geometry: BeamGeometry | None = None
    densities: np.ndarray | None = None
    box: tuple | None = None

    @classmethod
    def from_data(cls, dat, geometry=None):
        """From io.read_data's dict; `geometry` as the beam's own (None: the data file's header lines)."""
        if geometry is None and dat.get("geometry"):
            geometry = BeamGeometry.from_dict(dat["geometry"], source="data file")
        return cls(dat["positions"], dat["radii"], dat["bonds"], geometry,
                   dat.get("densities"), dat.get("box"))

    def as_data(self):
        """The beam as io.read_data gives it (positions, radii, bonds, densities, box)."""
        return dict(positions=self.positions, radii=self.radii, bonds=self.bonds, densities=self.densities,
                    box=self.box)


@dataclass(frozen=True)
class Rollers:
    """The four rollers of a four-point bending test: support span about `center` (None: the centre
    of the particles' extent), the upper rollers `load_offset` from it (None: span/4), the roller
    radius, and the particle and roller materials of their Hertz contacts."""
    span: float
    center: float | None = None
    load_offset: float | None = None
    radius: float = TABLE1.roller_radius
    particle: Material = COPPER
    roller: Material = STEEL


@dataclass(frozen=True)
class Loading:
    """The upper rollers' travel (None: params.TRAVEL_OVER_SPAN x the span), their speed in a DEM
    run (None: Table 1's) and the steps: the static path's load increments (None: params.STATIC_STEPS),
    a DEM run's time steps (None: travel / speed)."""
    travel: float | None = None
    speed: float | None = None
    steps: int | None = None

    def travel_for(self, span):
        return params.TRAVEL_OVER_SPAN * span if self.travel is None else self.travel


@dataclass(frozen=True)
class SolveOptions:
    """The static solver's options: bond length mode, the b, h of eq. (6) (nominal: the beam's
    nominal (b, h) or None; section: "nominal", "measured" or None), the fit window of the load,
    the cross-sections' x (None: the load lines and midspan), Newton tolerance, a progress callback."""
    length_mode: str = "surface"
    nominal: tuple | None = None
    section: str | None = None
    fit: tuple = params.FIT_WINDOW
    section_x: tuple | None = None
    tol: float = params.STATIC_TOL
    progress: Callable | None = None


@dataclass(frozen=True, eq=False)
class BreakableNetwork:
    """A stiffness network for the sequentially linear analysis: centres, pairs (M, 2) and their
    12 x 12 blocks, which pairs may break (bool or (M,)), and the bond radius, sigma_n, sigma_t
    (scalars or (M,), used where breakable); radii where the rollers need them."""
    positions: np.ndarray
    pairs: np.ndarray
    blocks: np.ndarray
    bond_radius: object
    sigma_n: object
    sigma_t: object
    breakable: object = True
    radii: np.ndarray | None = None


@dataclass(frozen=True)
class StrengthOptions:
    """The sequentially linear analysis' options: stop once the load (stop_rule: "displacement", the
    load at the largest travel; "critical", the critical load) falls below drop_fraction of the peak,
    or after max_breaks breaks or past max_travel; tie_tol (bonds within it of the critical ratio
    break together), tol (the critical travel's bisection); hertz_c (roller contact coefficient,
    None: the materials'), residual (of the updated factorisation), anchor_travel (anchors' distance
    from the rollers, None: 2 % of the span), bond length mode, a progress callback; subset_search: the
    critical-state search on the most stressed bonds where the loading allows it
    (strength.focused_critical_state: the same states, the whole network evaluated once per state)."""
    drop_fraction: float = params.SLA_DROP_FRACTION
    stop_rule: str = "displacement"
    max_breaks: int | None = None
    max_travel: float | None = None
    tie_tol: float = params.SLA_TIE_TOL
    tol: float = params.SLA_TOL
    hertz_c: float | None = None
    residual: float = params.SLA_RESIDUAL
    anchor_travel: float | None = None
    length_mode: str = "surface"
    progress: Callable | None = None
    subset_search: bool = True
