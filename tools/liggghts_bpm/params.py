"""Parameters of the seed paper, read from inputs/*.json: the one source of
defaults of every tool.

- Table 1 (inputs/table1_beam.json): beam size, support span, load span,
  roller positions and velocity (BeamGeometry);
- Table 2 (inputs/table2_materials.json): copper, steel supports, PVB bond
  material (Materials);
- Table 3 (inputs/table3_bonds.json): calibrated bond parameters E_b, nu_b,
  sigma_n, sigma_t, D_b, coordination (BondParams).

Values the paper does not give are marked in the files themselves
(`_assumed`, `_roller_radius`, ...)."""
from __future__ import annotations

import copy
import json
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]      # the checkout: inputs/, examples/, build/, out/
INPUTS = ROOT / "inputs"


def scale3(scale):
    """A beam scale as (sx, sy, sz): one positive number for all three, or three."""
    s = np.atleast_1d(np.asarray(scale, float))
    s = np.repeat(s, 3) if s.size == 1 else s
    if s.shape != (3,) or np.any(s <= 0):
        raise ValueError(f"scale must be one positive number or three, not {scale!r}")
    return tuple(float(v) for v in s)


def _deep_merge(base, over):
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load_params(path):
    """Read a JSON parameter file; "include": [files] (relative to it) are
    merged first, the file's own keys override them."""
    path = Path(path)
    raw = json.loads(path.read_text())
    merged = {}
    for inc in raw.pop("include", []):
        merged = _deep_merge(merged, load_params(path.parent / inc))
    merged = _deep_merge(merged, raw)
    merged.setdefault("_files", [])
    merged["_files"] = list(dict.fromkeys(merged["_files"] + [str(path)]))
    return merged


def sample_path(name):
    """inputs/<name> for a bare sample file name, else the path itself."""
    p = Path(name)
    return p if p.exists() or p.is_absolute() or len(p.parts) > 1 else INPUTS / p


@lru_cache(maxsize=None)
def _table(name):
    return load_params(INPUTS / name)


@dataclass(frozen=True)
class BondParams:
    """The musen/elastic bond coefficients (Table 3), in bond_coeff order
    E_b nu_b sigma_n sigma_t D_b, plus the generator's target coordination."""
    E_b: float
    nu_b: float
    sigma_n: float
    sigma_t: float
    D_b: float
    target_coordination: float = 6.0

    def coeff(self):
        """(E_b, nu_b, sigma_n, sigma_t, D_b): the bond_coeff arguments."""
        return (self.E_b, self.nu_b, self.sigma_n, self.sigma_t, self.D_b)

    def __str__(self):
        return " ".join(f"{v:g}" for v in self.coeff())

    def replace(self, **kw):
        return BondParams(**{**asdict(self), **kw})

    @classmethod
    def from_coeff(cls, values, base=None):
        """From the five bond_coeff numbers E_b nu_b sigma_n sigma_t D_b."""
        vals = [float(v) for v in values]
        if len(vals) != 5:
            raise ValueError(f"bond: five values E_b nu_b sigma_n sigma_t D_b, got {len(vals)}")
        E_b, nu_b, sn, st, D_b = vals
        if E_b <= 0 or D_b <= 0 or sn <= 0 or st <= 0 or not -1 < nu_b < 0.5:
            raise ValueError(f"bond: E_b, sigma_n, sigma_t, D_b must be positive and "
                             f"-1 < nu_b < 0.5 (got {vals})")
        base = base or table3_bonds()
        return cls(E_b, nu_b, sn, st, D_b, base.target_coordination)


@dataclass(frozen=True)
class Material:
    youngs_modulus: float
    poisson: float
    density: float | None = None


@dataclass(frozen=True)
class Materials:
    copper: Material
    steel_supports: Material
    pvb_bond: Material


@dataclass(frozen=True)
class BeamGeometry:
    """Beam box and the four-point bending set-up (Table 1, or a scaled
    beam's own). x along the length, y width, z height; SI units. The
    supports are centred on the beam at support_x, the upper rollers at
    load_x."""
    length: float
    width: float
    height: float
    support_span: float
    support_x: tuple
    load_x: tuple
    upper_roller_velocity: float
    roller_radius: float
    source: str = "Table 1"

    @property
    def center(self):
        return 0.5 * (self.support_x[0] + self.support_x[1])

    @property
    def load_offset(self):
        """Distance of each upper roller from the centre (L/4 for Table 1)."""
        return 0.5 * (self.load_x[1] - self.load_x[0])

    def to_dict(self):
        d = asdict(self)
        d["support_x"], d["load_x"] = list(self.support_x), list(self.load_x)
        return d

    @classmethod
    def from_dict(cls, d, source=None):
        need = ("support_span", "support_x", "load_x")
        missing = [k for k in need if k not in d]
        if missing:
            raise ValueError(f"bending geometry lacks {', '.join(missing)}")
        return cls(length=float(d.get("length", 0.0)), width=float(d.get("width", 0.0)),
                   height=float(d.get("height", 0.0)), support_span=float(d["support_span"]),
                   support_x=tuple(float(v) for v in d["support_x"]),
                   load_x=tuple(float(v) for v in d["load_x"]),
                   upper_roller_velocity=float(d.get("upper_roller_velocity")
                                               or table1_beam().upper_roller_velocity),
                   roller_radius=float(d.get("roller_radius") or table1_beam().roller_radius),
                   source=source or d.get("source", "given"))


def table1_beam():
    """Table 1: the full-scale beam and bending set-up."""
    t = _table("table1_beam.json")
    b, g = t["beam"], t["bending"]
    return BeamGeometry(length=b["length"], width=b["width"], height=b["height"],
                        support_span=g["support_span"], support_x=tuple(g["support_x"]),
                        load_x=tuple(g["load_x"]),
                        upper_roller_velocity=g["upper_roller_velocity"],
                        roller_radius=g["roller_radius"], source="Table 1")


def scaled_geometry(params, scale):
    """The bending set-up of a beam scaled by (sx, sy, sz): span and roller
    positions scale with the length, centred on the scaled beam."""
    beam, bend = params["beam"], params.get("bending", {})
    sx, sy, sz = scale
    length = beam["length"] * sx
    span = bend["support_span"] * sx
    xc = length / 2
    # load rollers: as in Table 1, load_span/2 from the centre (L/4 from the supports)
    half_load = 0.5 * bend.get("load_span", 0.5 * bend["support_span"]) * sx
    t1 = table1_beam()
    return BeamGeometry(length=length, width=beam["width"] * sy, height=beam["height"] * sz,
                        support_span=span, support_x=(xc - span / 2, xc + span / 2),
                        load_x=(xc - half_load, xc + half_load),
                        upper_roller_velocity=bend.get("upper_roller_velocity",
                                                       t1.upper_roller_velocity),
                        roller_radius=bend.get("roller_radius", t1.roller_radius),
                        source=f"Table 1 scaled by {list(scale)}")


def table2_materials():
    """Table 2: copper, steel supports, PVB bond material."""
    m = _table("table2_materials.json")["materials"]
    return Materials(
        copper=Material(m["copper"]["youngs_modulus"], m["copper"]["poisson"],
                        m["copper"]["density"]),
        steel_supports=Material(m["steel_supports"]["youngs_modulus"],
                                m["steel_supports"]["poisson"], m["steel_supports"]["density"]),
        pvb_bond=Material(m["pvb_bond"]["youngs_modulus"], m["pvb_bond"]["poisson"]))


def table3_bonds():
    """Table 3: the calibrated bond parameters."""
    b = _table("table3_bonds.json")["bonds"]
    return BondParams(E_b=b["E_b"], nu_b=b["nu_b"], sigma_n=b["sigma_n"],
                      sigma_t=b["sigma_t"], D_b=b["D_b"],
                      target_coordination=b["target_coordination"])


MATERIALS = table2_materials()
COPPER = MATERIALS.copper
STEEL = MATERIALS.steel_supports
TABLE1 = table1_beam()

# the accelerated default of DEM bending runs to failure (bpm fourpoint, the paper decks' massscale):
# masses x 9, time step x 3; E, peak load and travel at the peak within 2 % of real masses
# (bench/results_bending.md, doc/fourpoint.md); bpm bend keeps 1 (short runs: see bending.py)
MASS_SCALE = 9.0
# the DEM time step: dt = TIMESTEP_SAFETY / omega_max, omega_max^2 the largest of 3 sum(k_n)/m over the
# particles (bondlaw.stable_timestep; the paper decks' `safety`, on their stiffer bound 3 zmax k_n/m).
# Velocity Verlet is stable for dt omega < 2: on the main job's beam the runs go unstable between 1.8 and 2.4
# and up to 1.8 give E, the peak load and the travel at the peak within 0.6 % of real masses at dt 0.3/omega
# (bench/results_bending.md, "time step"); 1.2 keeps a factor 1.5-2 below the unstable ones.
TIMESTEP_SAFETY = 1.2
# checkpoints of DEM runs (liggghts_bpm.checkpoint): the default interval, and the wall time per particle-step
# and rank that turns it into steps: full-scale runs to failure on the 2-core VM, ~15,000 particles,
# 0.5-0.65 M steps in 590-680 s on 2 ranks (bench/fullscale_dem/*/result.json) -> 1.45e-7 s
CHECKPOINT_EVERY = "5min"
DEM_RANK_SECONDS_PER_PARTICLE_STEP = 1.45e-7
# the loading plan of DEM runs to failure (liggghts_bpm.loading, `bpm fourpoint --speedup S`; default off): the
# upper rollers at S x Table 1's speed until PLAN_SWITCH x the static path's travel at its first bond break (the
# DEM's first break came at 1.004-1.013 x it on the 15 archived full-scale beams), the first PLAN_RAMP of that
# travel a linear speed-up, its last PLAN_DECEL a linear slow-down; then Table 1's speed through every break.
# PLAN_SPEEDUP, PLAN_SWITCH: `bpm fourpoint`'s default plan (bench/results_loading_plan.md: E, the zone's E and
# the first break within 0.93 %, quasi-static, on a 62, 65.5, 67 and 69 % beam, every figure within 1.3 % on four;
# the kinetic check grows as S^2 / switch^2, 9.6e-3 on the 69 % one; the switch at 0.9 changed that beam's peak
# by -4.25 %).
PLAN_SPEEDUP = 3.2
PLAN_SWITCH = 0.7
PLAN_RAMP = 0.2
PLAN_DECEL = 0.15
# the default roller travel of an elastic bending test: 0.5 % of the support span (bpm bend, bpm static's
# four_point_bending_hertz, bpm study's --deflection, the gap diagnosis' simulations)
TRAVEL_OVER_SPAN = 0.005
TABLE3 = table3_bonds()
# the static path (liggghts_bpm.static, model.SolveOptions / Loading): load increments up to the travel, the
# fraction of the final load between which eq. (6) is fitted, Newton's tolerance on the Hertz contacts
STATIC_STEPS = 80
FIT_WINDOW = (0.15, 0.6)
STATIC_TOL = 1e-10
# the sequentially linear analysis (liggghts_bpm.strength, model.StrengthOptions): it stops once the load falls
# below SLA_DROP_FRACTION of its peak; bonds within SLA_TIE_TOL of the critical ratio break together; SLA_TOL is the
# critical travel's bisection tolerance, SLA_RESIDUAL the updated factorisation's
SLA_DROP_FRACTION = 0.6
SLA_TIE_TOL = 1e-6
SLA_TOL = 1e-9
SLA_RESIDUAL = 1e-6
