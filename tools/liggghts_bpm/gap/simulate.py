"""The simulator of the gap diagnosis: one composition, one packing seed, one effect -> apparent E.

Static fast path (valid for the linear modulus and the sequentially linear strength): the flat-faced reduced beam of
the generator (generator.generate with generator.flat_faces) at the campaign's scale, its bonded network
linearised (musen/elastic bond blocks, per-bond E and D), four-point bending on the DEM's supports
(four frictionless Hertz steel rollers, HertzSupports), the upper rollers driven down in equal steps.
The reported modulus is eq. (6) in its general four-point form E = F a^2 (3L - 4a)/(b h^3 d) with d the
load-point travel relative to the supports: the mean z travel of the particle rows under the load rollers
relative to the rows on the supports (the DEM analysis' E_beam), L and a the rows' x positions, F/d the
least-squares slope over the curve's linear part (beam_theory.fit_range, 15-60 % of the peak). The
steel rollers' indentation into the tiny beam's 1-3 surface particles is NOT in d: on the ~10x larger real
specimen it is a different, averaged quantity, and it belongs to the `compliance` effect (machine + roller
indentation); the crosshead-travel modulus is reported as info["E_crosshead"] (it adds ~8 % softening and
~30 % more packing scatter at the default scale).

Geometry follows the beam: span = Table 1 support span x scale_x, load points at L/4 from the supports,
roller radius = Table 1's 0.25 mm x scale_x; b and h are the beam's own (particle extent).

E is reported for the campaign's bond parameters (Table 3: E_b = 6 GPa). The bond part of the stiffness is
linear in E_b; the steel rollers' Hertz compliance is not, so E(E_b) is proportional to E_b only to the
extent the indentation is small (a few % of the travel at the default scale): the diagnosis rescales E
linearly (calibration absorbs the overall level).

DEFAULT_SCALE = (0.3, 0.4, 0.5): beam 1.281 x 0.1024 x 0.1175 mm, ~950 particles at 65.5 vol% Cu
(~4.3 mean diameters through the depth), span 1.08 mm (span/h = 9.2; Table 1 has 15.3, which at this
depth would need a beam 1.7x longer), one baseline solve ~0.3 s, one beam generation ~1.5 s (unloaded).
"""
from __future__ import annotations

import ast
import dataclasses
import hashlib
import json
import os
import pickle
import socket
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import backend
from . import effects as fx
from .common import base_path, modulus_from_curve
from .protocol import PROTOCOL, SimulationError
from .workers import Workers

def _source_hash(*paths):
    h = hashlib.sha1()
    for p in paths:
        h.update(Path(p).read_bytes())
    return h.hexdigest()[:10]


def package_dependencies(path):
    """Every module of the package that `path` imports, directly or through others (relative imports, read by
    `ast`, so the answer does not depend on what else happens to be imported), `path` included, sorted."""
    pkg_root = Path(__file__).resolve().parents[1]          # tools/liggghts_bpm
    seen, todo = set(), [Path(path).resolve()]
    while todo:
        f = todo.pop()
        if f in seen or not f.is_file():
            continue
        seen.add(f)
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, ast.ImportFrom) or node.level == 0:
                continue
            base = f.parent
            for _ in range(node.level - 1):
                base = base.parent
            if node.module:
                base = base.joinpath(*node.module.split("."))
                todo += [base.with_suffix(".py"), base / "__init__.py"]
            for alias in node.names:
                todo += [(base / alias.name).with_suffix(".py"), base / alias.name / "__init__.py"]
    return sorted(p for p in seen if pkg_root in p.parents)


_HERE = Path(__file__).resolve().parent
# cache keys change whenever any module a simulation runs through changes (the bond blocks of bondlaw.py and the
# defaults of params.py included), or any of the input tables; the beams' whenever the generator or its imports do
SIMULATION_SOURCES = (package_dependencies(__file__) + [_HERE / "outside.py"]
                      + [p for p in (backend.STATIC_KERNEL_SOURCE,) if p.exists()]       # the static solves' compiled part
                      + sorted(backend.INPUTS.glob("*.json")))
CODE_VERSION = "gap-sim-6-" + _source_hash(*SIMULATION_SOURCES)
BEAM_VERSION = "gap-beam-2-" + _source_hash(*package_dependencies(backend._gen.__file__),
                                            *sorted(backend.INPUTS.glob("*.json")))
DEFAULT_SCALE = (0.3, 0.4, 0.5)
STEPS = 30
POROSITY_EFFECTS = ("pores", "bridges")   # effects whose network depends on the porosity column
PRELOAD = 0.01          # the curve starts at a preload of 1 % of the final load (toe compensation)


@dataclass
class Campaign:
    """CAMPAIGN.json with defaults from inputs/ (Tables 1-4)."""
    calibrate_at: list = field(default_factory=lambda: [0.655])
    calibrate: list = field(default_factory=lambda: ["E_b"])
    scale: tuple = DEFAULT_SCALE
    seeds: list = field(default_factory=lambda: [1, 2, 3])
    base: str = "inputs/sample_65.5.json"


@dataclass
class SimPoint:
    cu_vol_frac: float
    porosity: float
    effect: str | None
    value: float | None
    seed: int
    E: float
    strength: float | None
    curve: tuple | None
    bond_forces: dict | None
    info: dict


# --------------------------------------------------------------------------- parameters

def composition_params(cu_vol_frac, porosity, campaign):
    """The base sample's parameters with the composition replaced: copper fraction, porosity and
    polymer = 1 - Cu - porosity (any composition, not only the five samples of inputs/)."""
    cu, po = float(cu_vol_frac), float(porosity)
    if not (0 < cu < 1) or not (0 <= po < 1) or cu + po >= 1:
        raise ValueError(f"composition: cu_vol_frac {cu} and porosity {po} must be fractions with "
                         f"cu + porosity < 1")
    params = backend.load_params(base_path(campaign))
    params.update(copper_vol_fraction=cu, porosity=po, polymer_vol_fraction=1 - cu - po,
                  name=f"gap_{cu:.4f}_{po:.4f}", table4_particles=None)
    params.setdefault("generator", {})["flat_faces"] = True
    return params


scale3 = backend.scale3         # (sx, sy, sz) of a campaign's scale: params.scale3


# --------------------------------------------------------------------------- caching

_MEMO: dict = {}


def _key(*parts):
    version = BEAM_VERSION if parts[0] == "beam" else CODE_VERSION
    return hashlib.sha1(json.dumps([version, *parts], sort_keys=True, default=str)
                        .encode()).hexdigest()[:24]


def cached(kind, parts, compute, cache_dir=None):
    """Memoise compute() in memory and, with cache_dir, on disk (pickle keyed by all arguments and
    CODE_VERSION)."""
    key = (kind, _key(kind, *parts))
    if key in _MEMO:
        return _MEMO[key]
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{kind}_{key[1]}.pkl"
        if path.exists():
            try:
                with open(path, "rb") as fh:
                    _MEMO[key] = pickle.load(fh)
                return _MEMO[key]
            except Exception:           # a truncated file from an interrupted run: recompute
                pass
    val = compute()
    _MEMO[key] = val
    if path is not None:
        write_entry(path, val)
    return val


def write_entry(path, val):
    """One cache entry, safe for several writers and readers on a shared file system: written whole under a
    name of its own (host, process, random), flushed to disk, then renamed onto the entry (atomic on POSIX, on
    NFS too); a reader sees the old entry, none, or the whole new one. Two writers of one key write the same
    value (the key hashes every input), so the last rename is as good as the first."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{socket.gethostname()}.{os.getpid()}.{uuid.uuid4().hex}.tmp")
    try:
        with open(tmp, "wb") as fh:
            pickle.dump(val, fh, protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


# --------------------------------------------------------------------------- beams and networks

def make_beam(cu_vol_frac, seed, scale, campaign, cache_dir=None):
    """Generated flat-faced beam (positions, radii, bonds of the fixed-Z rule, candidate pairs up to a
    tenth of a mean diameter for the proximity effects). The packing depends on the copper fraction
    only (the porosity is not part of the generator), so porosity is not in the key."""
    sc = scale3(scale)
    bp = base_path(campaign)

    def compute():
        params = composition_params(cu_vol_frac, 0.0, campaign)
        t0 = time.perf_counter()
        g = backend.generate(params, seed=int(seed), scale=sc)
        s = g["summary"]
        return dict(x=g["positions"], r=g["radii"], bonds=g["bonds"], scale=sc, seed=int(seed),
                    cu_vol_frac=float(cu_vol_frac), params=params,
                    summary=dict(particles=s["particles"], bonds=s["bonds"],
                                 mean_coordination=s["mean_coordination"],
                                 copper_vol_fraction=s["copper_vol_fraction"],
                                 max_overlap_rel=s["overlaps"]["max_rel"]),
                    seconds=time.perf_counter() - t0)
    return cached("beam", [float(cu_vol_frac), int(seed), sc, bp.read_text()], compute, cache_dir)


@dataclass
class Network:
    """A linearised bonded network: bonds with per-bond E, D; extra 12x12 blocks (contacts)."""
    x: np.ndarray
    r: np.ndarray
    bonds: np.ndarray
    E: np.ndarray
    nu: float
    D: np.ndarray
    extra_pairs: np.ndarray
    extra_blocks: np.ndarray
    info: dict
    sigma_n: float = 1.5e8              # bond strengths (Table 3), Pa: the static strength path's criterion
    sigma_t: float = 1.5e8


def base_network(beam):
    b = beam["params"]["bonds"]
    M = len(beam["bonds"])
    if b.get("diameter_rule", "min") != "min":
        raise ValueError("the gap simulator supports the bond diameter_rule 'min' only")
    return Network(x=beam["x"], r=beam["r"], bonds=beam["bonds"], E=np.full(M, float(b["E_b"])),
                   nu=float(b["nu_b"]), D=np.full(M, float(b["D_b"])),
                   extra_pairs=np.zeros((0, 2), int), extra_blocks=np.zeros((0, 12, 12)), info={},
                   sigma_n=float(b["sigma_n"]), sigma_t=float(b.get("sigma_t", b["sigma_n"])))


def network_blocks(net):
    return backend.bond_blocks(net.x, net.r, net.bonds, net.E, net.nu, net.D)


def stiffness(net, blocks=None):
    blocks = network_blocks(net) if blocks is None else blocks
    pairs, allb = net.bonds, blocks
    if len(net.extra_pairs):
        pairs = np.concatenate([net.bonds, net.extra_pairs])
        allb = np.concatenate([blocks, net.extra_blocks])
    return backend.assemble_blocks(len(net.x), pairs, allb)


# --------------------------------------------------------------------------- four-point bending

def bend(net, span, roller_radius, travel=None, steps=STEPS, want_bonds=True, want_strength=True):
    """Quasi-static four-point bending of `net` on frictionless Hertz rollers (the DEM's supports, as
    static.four_point_bending_hertz, with the stiffness assembled here so that effects can change
    it). Returns the curve (d: load-point rows' travel relative to the support rows, t: crosshead
    travel (proportional to time), F: load), E_app (eq. 6 on d), E_crosshead (eq. 6 on t, roller
    indentation included), per-bond forces."""
    t0 = time.perf_counter()
    x, r = net.x, net.r
    travel = backend.TRAVEL_OVER_SPAN * span if travel is None else travel
    geo = backend.roller_geometry(x, r, span, roller_radius)
    names = ("sup1", "sup2", "load1", "load2")
    rollers = [dict(x=geo[k]["x"], z=geo[k]["z"], dir=(0.0, 0.0 if k.startswith("sup") else -1.0))
               for k in names]
    # per-roller row means: d = mean of the support rows' z - mean of the load rows' z, each roller
    # weighted 1/2, so a rigid tilt of the beam on its frictionless supports cancels
    outputs = [(geo[k]["rows"], 2) for k in names]
    c = backend.hertz_coefficient(r, roller_radius)
    blocks = network_blocks(net)
    K = stiffness(net, blocks)
    base = np.concatenate([geo[k]["rows"] for k in names])
    _, _, fixed = backend.roller_anchors(x, r, geo, rollers, roller_radius, travel)
    model = backend.HertzSupports(K, x, r, rollers, roller_radius, c, fixed, base, outputs)
    def load_steps(travels):
        rows = []
        for d in travels:
            sol = model.solve(d)
            fz = sol["contacts"]["f"][:, 1]
            up_roll = model.pairs[:, 1] >= 2
            rows.append([d, -fz[up_roll].sum(), *sol["outputs"]])
        return np.array(rows), sol

    cur, sol = load_steps(travel * np.arange(steps + 1) / steps)
    F = cur[:, 1]
    for _ in range(3):
        if F[-1] > 0:
            break
        # no load at the end of the travel: the load rollers have not reached the beam (its top row under
        # them lies lower than the roller placement assumed): four times the travel
        travel *= 4.0
        cur, sol = load_steps(travel * np.arange(steps + 1) / steps)
        F = cur[:, 1]
    if not F[-1] > 0:
        raise RuntimeError(f"four-point bending: the rollers carry no load up to a travel of {travel:.3g} m")
    # preload (toe compensation, as testing standards do): with one or two particles per roller the
    # unloaded beam can rock on its frictionless supports at no force; the curve starts at the first
    # step that carries PRELOAD of the final load, deflections measured from there
    k0 = int(np.argmax(F >= PRELOAD * F[-1]))
    if k0 > steps // 2:
        # the rollers engaged late (a beam that rocks a long way): the same number of steps again over
        # the travel from the last unloaded step, so that the linear range keeps enough points
        cur, sol = load_steps(cur[k0 - 1, 0] + (travel - cur[k0 - 1, 0]) * np.arange(steps + 1) / steps)
        F = cur[:, 1]
        k0 = int(np.argmax(F >= PRELOAD * F[-1]))
    droll = cur[:, 0]
    cur, droll, F = cur[k0:], droll[k0:], F[k0:]
    z = cur[:, 2:6] - cur[0, 2:6]
    d_rows = 0.5 * (z[:, 0] + z[:, 1]) - 0.5 * (z[:, 2] + z[:, 3])
    xr = {k: geo[k]["x"] for k in names}
    L = xr["sup2"] - xr["sup1"]
    a = 0.5 * ((xr["load1"] - xr["sup1"]) + (xr["sup2"] - xr["load2"]))
    xrow = {k: float(np.mean(x[geo[k]["rows"], 0])) for k in names}
    L_rows = xrow["sup2"] - xrow["sup1"]
    a_rows = 0.5 * ((xrow["load1"] - xrow["sup1"]) + (xrow["sup2"] - xrow["load2"]))
    b, h = geo["b"], geo["h"]
    out = dict(d=d_rows, t=droll, F=F, L=L_rows, a=a_rows, b=b, h=h,
               support_x=[float(xr["sup1"]), float(xr["sup2"])],
               load_x=[float(xr["load1"]), float(xr["load2"])],
               E_app=modulus_from_curve(d_rows, F, L_rows, a_rows, b, h),
               E_crosshead=modulus_from_curve(droll - droll[0], F, L, a, b, h), preload_step=k0,
               particles=len(x), bonds=len(net.bonds), contacts=len(net.extra_pairs),
               Z=2 * len(net.bonds) / len(x), travel=travel, steps=steps,
               factor_seconds=model.factor_seconds)
    u = model.full_displacement(sol["g_c"]) if (want_bonds or want_strength) else None
    if want_bonds:
        out["bond_forces"] = bond_forces(net, blocks, u)
    if want_strength:
        out.update(flexural_strength(compression_contacts(net, u), span, roller_radius))
    out["seconds"] = time.perf_counter() - t0
    return out


def compression_contacts(net, u):
    """The network for the strength path: Cu-Cu contacts carry no tension, so the contacts that the elastic
    solution u puts in tension (below the neutral axis) are opened before the bonds start to break (the
    contacts opened later, as the cracks move the neutral axis up, are not followed: a first-order rule)."""
    if not len(net.extra_pairs):
        return net
    i, j = net.extra_pairs[:, 0], net.extra_pairs[:, 1]
    ue = np.concatenate([u.reshape(-1, 6)[i], u.reshape(-1, 6)[j]], axis=1)
    f_i = -np.einsum("mab,mb->ma", net.extra_blocks, ue)[:, :3]      # force on i from the contact
    n = net.x[i] - net.x[j]
    n /= np.linalg.norm(n, axis=1)[:, None]
    tension = -np.einsum("ma,ma->m", f_i, n) > 0                        # pulls i towards j
    return dataclasses.replace(net, extra_pairs=net.extra_pairs[~tension],
                               extra_blocks=net.extra_blocks[~tension],
                               info=dict(net.info, contacts_opened=int(tension.sum())))


def flexural_strength(net, span, roller_radius):
    """Flexural strength of the network by the static strength path (liggghts_bpm.strength: sequentially
    linear analysis on the same Hertz rollers, the DEM's breakage criterion, contacts unbreakable): eq. (7)
    at the peak load. Returns strength [Pa] and a small record of the failure (peak load, rows' deflection
    at the peak, bonds broken up to the peak, where the first cracks opened)."""
    res = backend.network_strength(net, net.sigma_n, net.sigma_t, backend.Rollers(span, radius=roller_radius))
    if "strength" not in res:
        raise RuntimeError(f"static strength path: no critical state found ({res.get('stop')})")
    return dict(strength=float(res["strength"]),
                strength_info=dict(F_max=float(res["F_max"]), d_rows_at_peak=float(res["d_rows_at_peak"]),
                                   broken_at_peak=int(res["broken_at_peak"]), breaks=len(res["breaks"]),
                                   stop=res["stop"], first_cracks=res.get("first_cracks"),
                                   seconds=float(res["seconds"])))


def bond_forces(net, blocks, u):
    """Per-bond forces of the solution u for the maps: centres (x, z), axial force F_n (tension > 0), shear
    force and bending-moment magnitudes, and the breakage stress sigma = F_n/A + M_b R/I (signed axial part,
    seed eq. 5) -- the loads and stresses of the static strength path (strength.bond_loads and
    breakage_stresses: the DEM kernel's definitions, the moment taken at the bond's midpoint)."""
    ld = backend.bond_loads(net.x, net.bonds, blocks, u)
    Rb = 0.5 * np.minimum(net.D, 2 * np.minimum(net.r[net.bonds[:, 0]], net.r[net.bonds[:, 1]]))
    sigma, _ = backend.breakage_stresses(ld["N"], ld["Ft"], ld["Mt"], ld["Mn"], Rb)
    mid = 0.5 * (net.x[net.bonds[:, 0]] + net.x[net.bonds[:, 1]])
    out = dict(x=mid[:, 0], z=mid[:, 2], y=mid[:, 1], F_n=ld["N"], F_t=ld["Ft"], M_b=ld["Mt"],
               sigma_max=sigma)
    return {k: np.asarray(v).astype(np.float32) for k, v in out.items()}     # for maps: halves the disk cache


# --------------------------------------------------------------------------- simulate

def geometry(scale, span_factor=1.0):
    """Support span (Table 1's 3.6 mm x scale_x x span_factor) and roller radius (Table 1's 0.25 mm x scale_x)."""
    sx = scale3(scale)[0]
    span = backend.TABLE1.support_span * sx * span_factor
    return span, backend.TABLE1.roller_radius * sx


MEASUREMENT_KEYS = {"span_factor": (0.1, 100.0), "rate_factor": (1e-3, 1e3), "b_factor": (0.1, 100.0),
                    "h_factor": (0.1, 100.0)}
BEAM_SPAN_RANGE = (0.5, 1.15)    # the simulated beam's span x this must fit on the beam


def beam_span_factor(measurement):
    """The simulated beam's span relative to its Table 1 test: the specimen's slenderness (span/h) relative to
    Table 1's, span_factor / h_factor. A specimen scaled as a whole is bent as Table 1's; its absolute size enters
    only the size effect (its height) and the machine compliance (its stiffness b h^3/L^3)."""
    return measurement["span_factor"] / measurement["h_factor"]


def check_measurement(measurement):
    """The test of an EXP.csv row relative to Table 1's (data.Setup.measurement): "span_factor" (the specimen's
    support span, load points at L/4), "rate_factor" q (crosshead speed x q; only rate-dependent effects
    respond), "b_factor", "h_factor" (the specimen's width and height). The simulated beam is bent at its span x
    beam_span_factor (the slenderness ratio; in [0.5, 1.15]: the beam must hold the span, same rollers); the
    machine compliance acts on the specimen's own stiffness, the size effect on its height. None: Table 1's
    test."""
    m = dict(span_factor=1.0, rate_factor=1.0, b_factor=1.0, h_factor=1.0)
    for k, v in (measurement or {}).items():
        if k not in MEASUREMENT_KEYS:
            raise ValueError(f"measurement: unknown key {k!r} (known: {', '.join(MEASUREMENT_KEYS)})")
        lo, hi = MEASUREMENT_KEYS[k]
        if not lo <= float(v) <= hi:
            raise ValueError(f"measurement: {k} = {v} outside [{lo}, {hi}]")
        m[k] = float(v)
    lo, hi = BEAM_SPAN_RANGE
    if not lo <= beam_span_factor(m) <= hi:
        raise ValueError(f"measurement: span_factor / h_factor = {beam_span_factor(m):.4g} (the specimen's "
                         f"slenderness span/h relative to Table 1's) outside [{lo}, {hi}]: the simulated beam "
                         f"cannot hold that span")
    return m


def baseline_solve(cu_vol_frac, seed, campaign, cache_dir=None, scale=None, span_factor=1.0):
    sc = scale3(campaign.scale if scale is None else scale)

    def compute():
        bm = make_beam(cu_vol_frac, seed, sc, campaign, cache_dir)
        span, R = geometry(sc, span_factor)
        return bend(base_network(bm), span, R)
    return cached("solve0", [float(cu_vol_frac), int(seed), sc, base_path(campaign).read_text(),
                             float(span_factor)], compute, cache_dir)


def simulate(request, campaign, *, want_curve=False, want_bonds=False, cache_dir=None, effect_impl=None):
    """Apparent flexural modulus of one protocol.SimRequest (composition, packing seed, one effect at one value,
    the row's test) on the campaign's beams (effect None or value == INFO[effect].baseline_value: the
    baseline). Deterministic; cached in memory and under cache_dir. The request's measurement: the row's test
    (check_measurement: span_factor, rate_factor, b_factor, h_factor); () = Table 1's test. effect_impl: an effect
    the library does not have (a twin's: outside.implementation(effect)), (value, ctx) -> solve, under a name
    not in the library."""
    t0 = time.perf_counter()
    effect, value = request.effect, request.value
    if effect_impl is not None:
        if effect in fx.EFFECTS or effect is None:
            raise ValueError(f"effect_impl is for effects outside the library, not {effect!r}")
    elif effect is not None and effect not in fx.EFFECTS:
        raise ValueError(f"unknown effect {effect!r}; known: {', '.join(fx.EFFECTS)}")
    cu, po, seed = request.cu_vol_frac, request.porosity, request.seed
    composition_params(cu, po, campaign)            # validates the composition
    sc = scale3(campaign.scale)
    meas = check_measurement(request.measurement_dict())
    sf = beam_span_factor(meas)
    base = baseline_solve(cu, seed, campaign, cache_dir, span_factor=sf)
    if effect_impl is None and (effect is None or value == fx.INFO[effect].baseline_value):
        res = base
    else:
        ctx = fx.Context(cu_vol_frac=cu, porosity=po, seed=seed, scale=sc, campaign=campaign,
                         cache_dir=cache_dir, baseline=base, span_factor=meas["span_factor"],
                         rate_factor=meas["rate_factor"],
                         beam=lambda: make_beam(cu, seed, sc, campaign, cache_dir),
                         network=lambda: base_network(make_beam(cu, seed, sc, campaign, cache_dir)),
                         b_factor=meas["b_factor"], h_factor=meas["h_factor"],
                         bend=lambda net: bend(net, *geometry(sc, sf)),
                         solve_at_scale=lambda c, s, sd: baseline_solve(c, sd, campaign, cache_dir, s, sf),
                         beam_at=lambda c, sd: make_beam(c, sd, sc, campaign, cache_dir))
        # size and coordination: a reference from the campaign's seeds (size: at fx.SIZE_COMPOSITIONS)
        extra = [list(campaign.seeds), list(campaign.calibrate_at)] if (
            effect in ("size", "coordination") or effect_impl is not None) else []
        # the composition's porosity enters only the effects that use it (voids, bridge geometry): the
        # others share their solves between experiments that report different porosities
        po_key = po if effect in POROSITY_EFFECTS or effect_impl is not None else None
        run = (lambda: fx.apply(effect, value, ctx)) if effect_impl is None else (lambda: effect_impl(value, ctx))
        key_value = value if effect_impl is None else list(np.atleast_1d(np.asarray(value, dtype=float)))
        res = cached("solve", [cu, po_key, effect, key_value, seed, sc, base_path(campaign).read_text(), extra,
                               meas], run, cache_dir)
    bm_summary = make_beam(cu, seed, sc, campaign, cache_dir)["summary"]
    info = dict(particles=res["particles"], bonds=res["bonds"], Z=res["Z"],
                contacts=res.get("contacts", 0), b=res["b"], h=res["h"], height=res["h"], span=res["L"],
                support_x=res["support_x"], load_x=res["load_x"],
                load_offset=res["a"], E_crosshead=res["E_crosshead"], E_baseline=base["E_app"],
                scale=sc, beam=bm_summary, measurement=meas, solve_seconds=res["seconds"],
                seconds=time.perf_counter() - t0, code_version=CODE_VERSION)
    info.update(res.get("effect_info", {}))
    if "strength_info" in res:
        info["strength_info"] = res["strength_info"]
    curve = (np.asarray(res["d"]), np.asarray(res["F"])) if want_curve else None
    return SimPoint(cu_vol_frac=cu, porosity=po, effect=effect, value=value, seed=seed,
                    E=float(res["E_app"]), strength=res.get("strength"), curve=curve,
                    bond_forces=res.get("bond_forces") if want_bonds else None, info=info)


simulate.check_measurement = check_measurement     # what a row's test may be (the pipeline asks the simulator)
simulate.protocol = PROTOCOL                        # simulate(request, campaign, ...): protocol.py
simulate.supports = frozenset({"curve", "bonds", "measurement"})   # beyond E: inference.supports


# --------------------------------------------------------------------------- batches on several cores

def _run_group(args):
    campaign, group, skip_failures, options = args
    out = []
    for idx, request in group:
        try:
            out.append((idx, simulate(request, campaign, **options)))
        except (RuntimeError, ValueError) as err:   # e.g. a packing the rollers cannot load (twins take a spare one)
            if not skip_failures:
                what = "the baseline" if request.effect in (None, "none") else f"{request.effect} = {request.value}"
                test = f", test {dict(request.measurement)}" if request.measurement else ""
                raise SimulationError(f"the simulation of {100 * request.cu_vol_frac:g} vol.% Cu at porosity "
                                      f"{request.porosity:g}, packing seed {request.seed}, {what}{test} failed: "
                                      f"{err}") from err
            out.append((idx, None))
    return out


def _prepare_beam(args):
    cu, seed, scale, campaign, cache_dir = args
    try:
        baseline_solve(cu, seed, campaign, cache_dir, scale)
    except (RuntimeError, ValueError):      # its group's requests fail again and say so (_run_group)
        return False
    return True


def split_groups(groups, tasks):
    """Groups of requests cut into about `tasks` tasks (at least one per group, none cut when there are as many
    groups): many workers need more tasks than (composition, seed) groups. Returns (tasks, one request per
    group that was cut: its beam is prepared first)."""
    if len(groups) >= tasks:
        return groups, []
    total = sum(len(g) for g in groups)
    size = max(1, -(-total // tasks))
    out, cut = [], []
    for g in groups:
        parts = [g[k:k + size] for k in range(0, len(g), size)]
        if len(parts) > 1:
            cut.append(g[0][1])
        out += parts
    return sorted(out, key=len, reverse=True), cut


def simulate_batch(requests, campaign, *, cache_dir=None, processes=2, skip_failures=False, scheduler=None,
                   want_curve=False, effect_impl=None):
    """simulate() for many protocol.SimRequests on `processes` worker processes, or on the workers of the Dask
    scheduler `scheduler` (workers.Workers); returns the SimPoints in request order (None for a packing the
    rollers cannot load, with skip_failures). want_curve and effect_impl apply to every request. Requests are
    grouped by (composition, seed) so that each beam is generated once; the size effect's larger beams are
    solved first as tasks of their own. Results are identical to serial calls (deterministic). Without a
    cache_dir the workers' results are still returned, but nothing is shared between groups."""
    pool = Workers(processes, scheduler)
    reqs = list(enumerate(requests))
    options = dict(cache_dir=cache_dir, want_curve=want_curve, effect_impl=effect_impl)
    if not pool.parallel or len(reqs) < 2:
        return [p for _, p in sorted(_run_group((campaign, reqs, skip_failures, options)), key=lambda t: t[0])]
    groups = {}
    for k, r in reqs:
        groups.setdefault((r.cu_vol_frac, r.seed), []).append((k, r))
    pre = []
    if any(r.effect == "size" and r.value != fx.INFO["size"].baseline_value for _, r in reqs):
        big = tuple(fx.SIZE_FACTOR * s for s in scale3(campaign.scale))
        pre = [(cu, int(s), sc, campaign, cache_dir) for cu in fx.SIZE_COMPOSITIONS for s in campaign.seeds
               for sc in (big, scale3(campaign.scale))]
    # largest groups first (better balance)
    order = sorted(groups.values(), key=len, reverse=True)
    if cache_dir is not None:
        order, beams = split_groups(order, 2 * pool.count())
        # each beam and its baseline solved once, before its group's tasks share them through the cache
        pre += [(r.cu_vol_frac, r.seed, scale3(campaign.scale), campaign, cache_dir) for r in beams]
    if pre and cache_dir is not None:
        pool.map(_prepare_beam, pre)
    results = pool.map(_run_group, [(campaign, g, skip_failures, options) for g in order])
    flat = sorted((t for grp in results for t in grp), key=lambda t: t[0])
    return [p for _, p in flat]
