"""Inference of the gap diagnosis: calibration, held-out prediction, ranking, significance, verdict.

Pure functions on arrays and dataclasses; the simulator enters only through `collect_tables`, which calls a
`simulate(request, campaign, ...)` function (protocol.py) and returns `SimTables`.

Statistical model (all in log space, so a level factor is additive):
    y_i      = ln Q_exp,i            Q = E (and strength when given), i = composition
    m_i(p)   = ln mean_s Q_sim,i,s(p) (surrogate: PCHIP of ln Q_sim,i,s over the effect's grid, per seed)
    s_i^2    = (std_exp,i / sqrt(n_i) / Q_exp,i)^2            experiment's standard error, relative
    v_i(p)   = var_s(Q_sim,i,s) / S / mean_s(Q_sim,i,s)^2     seed scatter of the simulated mean, relative
    ln k(p)  = sum_K w_k (y_k - m_k(p)) / sum_K w_k,  w_k = 1/(s_k^2 + v_k),  var ln k = 1/sum_K w_k
               (level calibrated at the calibration composition(s) K only, as the paper calibrated E_b)
    r_h(p)   = y_h - m_h(p) - ln k(p)   for the predicted compositions h
    Cov(r)   = diag(s_h^2 + v_h) + var(ln k) 11^T   (the calibration error is common to every prediction)
    chi2(p)  = r^T Cov^-1 r   (Sherman-Morrison form below)
The baseline has no free parameter (p = off); an effect has one, fitted by minimising chi2 over the
predicted compositions (grid scan + scipy.optimize.minimize_scalar). Held-out errors are leave-one-
composition-out over the predicted compositions: p fitted without h, then h predicted.
"""
from __future__ import annotations

import dataclasses
import functools
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy import interpolate, optimize, stats

from . import evidence as ev
from .data import Setup
from .protocol import SimRequest, SimulationError

ALPHA = 0.01          # significance level of "there is a gap" and "the effect is better than the baseline"
ALPHA_SEPARATE = 0.05  # level at which the best effect must beat each rival to be named alone
DENSE_PER_INTERVAL = 12
UNIFORM_TOL = 1e-9    # |change of ln E between compositions| below which an effect is one factor for all
N_BOOT = 300


# ------------------------------------------------------------------------------------------------ tables
@dataclass
class ModelTable:
    """Simulated quantities of one model family along its parameter grid: arrays (n_grid, n_comp, n_seed)."""
    name: str                 # "baseline" or the effect's name
    grid: np.ndarray          # parameter values (one dummy value for the baseline)
    E: np.ndarray
    strength: np.ndarray | None = None
    note: str | None = None   # what the simulator says about the family on this campaign (its "effect_note")

    @property
    def uniform(self):
        """Every grid value changes every composition by one factor (seed by seed): calibration absorbs it."""
        logE = np.log(self.E)
        d = logE - logE[:1]
        return bool(np.all(np.abs(d - d[:, :1, :]) <= UNIFORM_TOL))


@dataclass
class SimTables:
    cu: np.ndarray
    porosity: np.ndarray
    seeds: tuple
    baseline: ModelTable
    effects: dict             # name -> ModelTable
    n_calls: int = 0
    seconds: float = 0.0
    notes: list = field(default_factory=list)        # effect grid values the simulator could not complete

    @functools.cached_property
    def seed_rho(self):
        """{quantity: rho_in_covariance} of the baseline's seeds, once per set of tables (seed_rho)."""
        return seed_rho(self.baseline)


def row_request(composition, effect, value, seed):
    """The SimRequest of one EXP.csv row in its own test (span_mm, b_mm, h_mm, rate_mm_s as the request's
    measurement; none for Table 1's test)."""
    c = composition
    return SimRequest(c.cu_vol_frac, c.porosity, effect, value, seed, c.setup.measurement() or ())


def row_requests(experiment, seeds, jobs):
    """row_request of every row x seed x (effect, value)."""
    return [row_request(c, effect, value, s) for c in experiment.compositions for s in seeds
            for effect, value in jobs]


@dataclass(frozen=True, eq=False)
class SimulationRuns:
    """How collect_tables gets its simulations. memo: dict shared between diagnoses (benchmark: every twin of
    one campaign needs the same runs); cache_dir: the simulator's disk cache (None: none); batch: optional
    simulate_batch(requests, campaign, cache_dir=, processes=) running SimRequests on `processes` worker
    processes, called per chunk of (composition, seed) groups for the progress."""
    memo: dict | None = None
    cache_dir: object = None
    batch: Callable | None = None
    processes: int = 2


def collect_tables(experiment, campaign, simulate, infos, runs: SimulationRuns | None = None, progress=None,
                   effects=None):
    """Run (or reuse from runs.memo) every simulation the diagnosis needs and arrange them as SimTables.
    progress(done, total, elapsed_s): called as simulations finish."""
    runs = runs or SimulationRuns()
    memo = {} if runs.memo is None else runs.memo
    cache_dir, batch, processes = runs.cache_dir, runs.batch, runs.processes
    cu = np.array([c.cu_vol_frac for c in experiment.compositions])
    por = np.array([c.porosity for c in experiment.compositions])
    seeds = tuple(campaign.seeds)
    names = list(infos) if effects is None else list(effects)
    jobs = [(None, None)] + [(name, float(v)) for name in names for v in sorted(infos[name].grid)]
    total = len(jobs) * len(cu) * len(seeds)
    t0, calls = time.perf_counter(), 0
    failures = {}
    requests = row_requests(experiment, seeds, jobs)
    done = sum(r.key() in memo for r in requests)
    missing = [r for r in requests if r.key() not in memo]
    kwargs = {} if cache_dir is None else {"cache_dir": cache_dir}
    if batch is not None and len(missing) > 1:
        groups = {}
        for r in missing:
            groups.setdefault((r.cu_vol_frac, r.seed), []).append(r)
        groups = list(groups.values())
        step = max(processes * 2, 1)
        for k in range(0, len(groups), step):
            chunk = [r for g in groups[k:k + step] for r in g]
            points = batch(chunk, campaign, processes=processes, skip_failures=True, **kwargs)
            for r, pt in zip(chunk, points):
                memo[r.key()] = pt
            calls += len(chunk)
            done += len(chunk)
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    else:
        for r in missing:
            try:
                memo[r.key()] = simulate(r, campaign, **kwargs)
            except (RuntimeError, ValueError) as err:   # the effect's grid loses this value (below)
                memo[r.key()] = None
                failures[r.key()] = str(err)
            calls += 1
            done += 1
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    if progress is not None and not missing:
        progress(total, total, time.perf_counter() - t0)
    comps = experiment.compositions

    def point(c, effect, value, seed):
        return memo[row_request(c, effect, value, seed).key()]

    notes = []
    failed = [row_request(c, None, None, s) for c in comps for s in seeds if point(c, None, None, s) is None]
    if failed:
        r = failed[0]
        if r.key() not in failures:                  # a worker's failure: run it here for its message
            try:
                simulate(r, campaign, **kwargs)
            except (RuntimeError, ValueError) as err:
                failures[r.key()] = str(err)
        raise SimulationError(f"the baseline simulation of {100 * r.cu_vol_frac:g} vol.% Cu at porosity "
                              f"{r.porosity:g}, packing seed {r.seed} failed"
                              + (f": {failures[r.key()]}" if r.key() in failures else "")
                              + (f" (and {len(failed) - 1} more)" if len(failed) > 1 else ""))

    def simulated(name, values):
        """The grid values whose every (row, seed) simulation succeeded; the others named in the notes."""
        kept = [v for v in values if all(point(c, name, v, s) is not None for c in comps for s in seeds)]
        lost = [v for v in values if v not in kept]
        if lost:
            notes.append(f"{name}: the simulator could not complete {name} = "
                         f"{', '.join(f'{v:g}' for v in lost)} at one or more rows or seeds (e.g. a network "
                         f"the rollers cannot load): its grid is {', '.join(f'{v:g}' for v in kept)} here")
        return kept

    def table(name, effect, values):
        E = np.array([[[point(c, effect, v, s).E for s in seeds] for c in comps] for v in values], dtype=float)
        S = [[[point(c, effect, v, s).strength for s in seeds] for c in comps] for v in values]
        S = None if any(x is None for a in S for b in a for x in b) else np.array(S, dtype=float)
        last = point(comps[0], effect, values[-1], seeds[0])
        note = (getattr(last, "info", None) or {}).get("effect_note")
        return ModelTable(name=name, grid=np.array([0.0 if v is None else v for v in values]), E=E, strength=S,
                          note=note)

    base = table("baseline", None, [None])
    effs = {name: table(name, name, simulated(name, sorted(float(v) for v in infos[name].grid))) for name in names}
    return SimTables(cu=cu, porosity=por, seeds=seeds, baseline=base, effects=effs, n_calls=calls,
                     seconds=time.perf_counter() - t0, notes=notes)


# ------------------------------------------------------------------------------------------- surrogate
class Surrogate:
    """ln mean_s Q(p) and the relative variance of the seed mean, from PCHIP of ln Q per composition and seed."""

    def __init__(self, grid, Q, unshared=1.0):
        self.grid = np.asarray(grid, dtype=float)
        self.unshared = float(unshared)   # (1 - rho): the seed variance's part not shared by every row
        self.logQ = np.log(np.asarray(Q, dtype=float))          # (n_grid, C, S)
        self.n_seed = self.logQ.shape[2]
        if len(self.grid) > 1:
            self._interp = interpolate.PchipInterpolator(self.grid, self.logQ, axis=0, extrapolate=False)
        else:
            self._interp = None

    @property
    def bounds(self):
        return float(self.grid[0]), float(self.grid[-1])

    def dense(self):
        if len(self.grid) == 1:
            return self.grid.copy()
        parts = [np.linspace(a, b, DENSE_PER_INTERVAL, endpoint=False) for a, b in zip(self.grid[:-1],
                                                                                    self.grid[1:])]
        return np.concatenate(parts + [self.grid[-1:]])

    def __call__(self, p):
        """p: array (J,) -> (m (J, C), v (J, C))."""
        p = np.atleast_1d(np.asarray(p, dtype=float))
        if self._interp is None:
            lq = np.repeat(self.logQ, len(p), axis=0)
        else:
            lq = self._interp(np.clip(p, *self.bounds))
        q = np.exp(lq)
        mean = q.mean(axis=2)
        if self.n_seed < 2:
            return np.log(mean), np.zeros_like(mean)
        cv2 = q.var(axis=2, ddof=1) / mean ** 2
        cv2 = predictive_variance(cv2, np.full(cv2.shape[-1], self.n_seed - 1))
        return np.log(mean), self.unshared * cv2 / self.n_seed


# ------------------------------------------------------------------------------------------ statistics
@dataclass
class Quantity:
    """One measured quantity (E or strength) at every composition, in log space."""
    name: str
    value: np.ndarray         # Pa
    y: np.ndarray             # ln value
    s2: np.ndarray            # relative variance of the measured mean
    level_calibrated: bool    # ln k fitted at the calibration compositions (E_b; sigma_b for strength)
    in_verdict: bool = True


PRIOR_DOF = 4.0  # weight (in degrees of freedom) of the pooled CV in the per-composition variance


def shrink_variance(cv2, dof, prior_dof=PRIOR_DOF):
    """Per-composition relative variances shrunk towards their pooled value (last axis = compositions).

    With n = 3-5 specimens or 3 seeds a sample variance has 2-4 degrees of freedom and is often several times
    too small; the pooled CV over the compositions (the same test, the same material family) is the prior:
    cv2_i <- max(cv2_i, (dof_i cv2_i + prior_dof cv2_pooled) / (dof_i + prior_dof))  (the conjugate scaled-inverse-
    chi2 mean, never below the composition's own estimate).
    """
    cv2 = np.asarray(cv2, dtype=float)
    dof = np.asarray(dof, dtype=float)
    pooled = (cv2 * dof).sum(axis=-1, keepdims=True) / max(dof.sum(), 1e-300)
    shrunk = (dof * cv2 + prior_dof * pooled) / (dof + prior_dof)
    # never below the composition's own estimate: the scatter may differ between compositions (the packing
    # scatter of the simulator is largest near 65.5 %), and an underestimated band makes a false gap
    return np.maximum(shrunk, cv2)


def predictive_variance(cv2, dof, prior_dof=PRIOR_DOF):
    """The shrunk variance as the variance of a prediction: a variance estimated with nu = dof + prior_dof degrees
    of freedom makes the residual Student-t, whose variance is nu/(nu - 2) times the scale (the posterior mean of
    the scaled-inverse-chi2). Without it a gap test on 3 specimens and 3 seeds fires at 2.5x its level."""
    nu = np.asarray(dof, dtype=float) + prior_dof
    return shrink_variance(cv2, dof, prior_dof) * nu / (nu - 2.0)


def quantities_from_experiment(experiment, calibrate):
    comps = experiment.compositions
    n = np.array([c.n for c in comps], dtype=float)
    E = np.array([c.E for c in comps])
    cv2 = predictive_variance(np.array([(c.E_std / c.E) ** 2 for c in comps]), n - 1)
    q = [Quantity("E", E, np.log(E), cv2 / n, True)]
    if experiment.has_strength:
        S = np.array([c.strength for c in comps])
        s2 = predictive_variance(np.array([(c.strength_std / c.strength) ** 2 for c in comps]), n - 1) / n
        q.append(Quantity("strength", S, np.log(S), s2, "sigma_b" in calibrate,
                          in_verdict="sigma_b" in calibrate))
    return q


def level_and_chi2(y, s2, m, v, cal, pred, calibrated=True, deviance=False):
    """Vectorised calibration + chi2. y (..., C) data; m, v (J, C) model. cal, pred: index arrays.

    Returns ln k (..., J), var ln k (J,), chi2 (..., J) over `pred`; with deviance=True the third item is
    chi2 + ln det(Sigma)/det(Sigma at v = 0), Sigma = D + vk 11^T: -2 ln p(y_pred | y_cal) up to a constant
    that does not depend on the model, so that a parameter value with a wide seed band is not preferred
    merely because its band is wide.
    """
    y = np.asarray(y)[..., None, :]                      # (..., 1, C)
    if calibrated:
        wk = 1.0 / (s2[cal] + v[:, cal])                 # (J, K)
        vk = 1.0 / wk.sum(axis=1)                        # (J,)
        logk = ((y[..., cal] - m[:, cal]) * wk).sum(axis=-1) * vk
    else:
        vk = np.zeros(m.shape[0])
        logk = np.zeros(y.shape[:-2] + (m.shape[0],))
    r = y[..., pred] - m[:, pred] - logk[..., None]      # (..., J, H)
    D = s2[pred] + v[:, pred]
    a = (r ** 2 / D).sum(axis=-1)
    b = (r / D).sum(axis=-1)
    c = (1.0 / D).sum(axis=-1)
    chi2 = a - vk * b ** 2 / (1.0 + vk * c)              # r^T (D + vk 11^T)^-1 r
    if deviance:
        # det(D + vk 11^T) = prod(D) (1 + vk 1^T D^-1 1), relative to the data-only covariance (v = 0)
        s2p = s2[pred]
        vk0 = 1.0 / (1.0 / s2[cal]).sum() if calibrated else 0.0
        chi2 = chi2 + (np.log(D / s2p).sum(axis=-1) + np.log1p(vk * c)
                       - np.log1p(vk0 * (1.0 / s2p).sum()))
    return logk, vk, chi2


def relative_error_at(y, s2, m, v, cal, pred, calibrated=True):
    """E_model/E - 1 at the predicted rows for one model row (m, v: (1, C)), the level ln k calibrated on the
    calibration rows of y (..., C): (..., H)."""
    logk, _, _ = level_and_chi2(y, s2, m, v, cal, pred, calibrated)
    return np.exp(m[0, pred] + logk - np.asarray(y)[..., pred]) - 1.0


def prediction(q, m, v, cal, j, logk, vk):
    """Predicted ln Q, relative error and z at every composition for model row j."""
    pred_log = m[j] + logk
    var = q.s2 + v[j] + vk
    return dict(E_sim=np.exp(pred_log), E_sim_std=np.exp(pred_log) * np.sqrt(v[j] + vk),
                residual=q.value / np.exp(pred_log) - 1.0, rel_error=np.exp(pred_log) / q.value - 1.0,
                z=(q.y - pred_log) / np.sqrt(var), sigma=np.sqrt(var))


@dataclass
class Fit:
    name: str
    value: float | None
    chi2: float              # r^T Sigma^-1 r of the held-out compositions at the fitted value
    dense_index: int
    deviance: float = float("nan")   # chi2 + ln det Sigma (relative): the criterion that is minimised


# Effects in series with the specimen (effects.apply_compliance: E_app = E/(1 + C k), k ~ E): a pair with one of
# them is not a product. A --simulator's effect says so by an `in_series` attribute of its info.
SERIES_EFFECTS = frozenset({"compliance"})


def in_series(infos, name):
    """Whether the effect `name` of `infos` acts in series with the specimen (pair_change)."""
    return bool(getattr((infos or {}).get(name), "in_series", name in SERIES_EFFECTS))


def pair_change(d_a, d_b, series=(False, False)):
    """The change of ln Q of two effects at once from each one's own change d = ln Q_effect - ln Q_0. Effects
    multiply (d_a + d_b), but for one in series with the specimen, E_app = E/(1 + x E/E_0) with x = e^-d - 1
    its compliance at the baseline, so d = d_a - ln(1 + x_b e^d_a); two in series add their compliances,
    d = -ln(1 + x_a + x_b). Either effect at its baseline value (d = 0) gives the other one exactly."""
    a_series, b_series = series
    if a_series and b_series:
        return -np.log1p(np.expm1(-d_a) + np.expm1(-d_b))
    if a_series:
        d_a, d_b = d_b, d_a
    if a_series or b_series:
        return d_a - np.log1p(np.expm1(-d_b) * np.exp(d_a))
    return d_a + d_b


def combine_effects(m_a, v_a, m_b, v_b, m_0, v_0, series=(False, False)):
    """Two effects at once from their single-effect seed means m (ln Q) and seed variances v (broadcasting): the
    mean as pair_change (a product, or the series law where an effect is in series with the specimen), the seed
    scatter's ratios to the baseline's multiplied, v = v_a v_b / v_0 -- either effect at its baseline value gives
    the other one exactly, band included."""
    return m_0 + pair_change(m_a - m_0, m_b - m_0, series), v_a * v_b / np.maximum(v_0, 1e-300)


class ModelFamily:
    """One model (baseline or effect) with its surrogate per quantity, evaluated on a dense parameter grid."""

    def __init__(self, table, quantities, cal, pred, combine=None, baseline_value=None, seed_rho=None,
                 in_series=False):
        """seed_rho: {quantity: rho}, the packing seeds' correlation across rows put into the band
        (seed_correlation's rho_in_covariance of the baseline; none: independent seeds). in_series: the effect is
        in series with the specimen (in_series; how a pair combines it)."""
        self.name = table.name if table is not None else combine[0]
        self.baseline_value = baseline_value
        self.in_series = bool(in_series)
        self.quantities = [q for q in quantities if self._has(table, q, combine)]
        self.cal, self.pred = np.asarray(cal), np.asarray(pred)
        seed_rho = seed_rho or {}
        if combine is None:
            self.surr = {q.name: Surrogate(table.grid, table.E if q.name == "E" else table.strength,
                                           unshared_seed_fraction(seed_rho.get(q.name, 0.0), q.level_calibrated))
                         for q in self.quantities}
            any_s = next(iter(self.surr.values()))
            self.P = any_s.dense()
            self.axes = (self.P,)                    # the parameter grid(s) the marginal likelihood integrates
            self.MV = {k: s(self.P) for k, s in self.surr.items()}
        else:  # two effects combined from their single-effect surrogates (combine_effects)
            _, fa, fb, fbase = combine
            self.quantities = [q for q in quantities if q.name in fa.MV and q.name in fb.MV]
            na, nb = len(fa.P), len(fb.P)
            self.P = np.stack(np.meshgrid(fa.P, fb.P, indexing="ij"), axis=-1).reshape(-1, 2)
            self.axes = (fa.P, fb.P)
            self.MV = {}
            for q in self.quantities:
                ma, va = fa.MV[q.name]
                mb, vb = fb.MV[q.name]
                m0, v0 = fbase.MV[q.name]
                m, v = combine_effects(ma[:, None, :], va[:, None, :], mb[None, :, :], vb[None, :, :], m0[0], v0[0],
                                       (fa.in_series, fb.in_series))
                self.MV[q.name] = (m.reshape(na * nb, -1), v.reshape(na * nb, -1))
            self.surr = None

    @staticmethod
    def _has(table, q, combine):
        if combine is not None:
            return True
        return q.name == "E" or table.strength is not None

    def verdict_quantities(self):
        return [q for q in self.quantities if q.in_verdict]

    def chi2_all(self, pred=None, ys=None, deviance=True):
        """Deviance (or chi2) (..., J) summed over verdict quantities; ys: optional dict name -> (..., C)
        replicated data."""
        pred = self.pred if pred is None else np.asarray(pred)
        total = 0.0
        for q in self.verdict_quantities():
            m, v = self.MV[q.name]
            y = q.y if ys is None else ys.get(q.name, q.y)
            total = total + level_and_chi2(y, q.s2, m, v, self.cal, pred, q.level_calibrated, deviance)[2]
        return total

    def deviance_with_extra_variance(self, tau2, row=0):
        """Deviance of dense-grid row `row` with tau2 added to the model variance at the predicted compositions
        (an unknown departure from the model there: the "none of these" alternative)."""
        total = 0.0
        extra = np.zeros(len(next(iter(self.MV.values()))[0][0]))
        extra[self.pred] = tau2
        for q in self.verdict_quantities():
            m, v = self.MV[q.name]
            total += level_and_chi2(q.y, q.s2, m[row:row + 1], v[row:row + 1] + extra, self.cal, self.pred,
                                    q.level_calibrated, True)[2][0]
        return float(total)

    def fit(self, pred=None, refine=True):
        """Maximum likelihood: the parameter value of least deviance (chi2 + ln det of the band)."""
        dev = self.chi2_all(pred)
        j = int(np.argmin(dev))
        value = self.P[j]
        best = float(dev[j])
        chi2 = self._chi2_row(j, pred)
        if refine and self.surr is not None and len(self.P) > 1:
            lo, hi = self.P[max(j - 1, 0)], self.P[min(j + 1, len(self.P) - 1)]
            if hi > lo:
                res = optimize.minimize_scalar(lambda p: float(self._chi2_at(p, pred)), bounds=(lo, hi),
                                               method="bounded", options={"xatol": 1e-6 * (hi - lo)})
                if res.success and res.fun < best:
                    value, best = float(res.x), float(res.fun)
                    chi2 = float(self._chi2_at(value, pred, deviance=False))
        return Fit(self.name, None if self.surr is not None and len(self.P) == 1 else value, chi2, j, best)

    def _chi2_row(self, j, pred):
        """Plain chi2 of dense-grid row j (the fit minimises the deviance; chi2 is reported)."""
        pred = self.pred if pred is None else np.asarray(pred)
        total = 0.0
        for q in self.verdict_quantities():
            m, v = self.MV[q.name]
            total += level_and_chi2(q.y, q.s2, m[j:j + 1], v[j:j + 1], self.cal, pred, q.level_calibrated)[2][0]
        return float(total)

    def _fit_at_baseline(self):
        p0 = self.P[0] if self.baseline_value is None else self.baseline_value
        j = int(np.argmin(np.abs(self.P - p0))) if self.P.ndim == 1 else 0
        return Fit(self.name, float(self.P[j]) if self.P.ndim == 1 else None, float("nan"), j)

    def _chi2_at(self, p, pred, deviance=True):
        total = 0.0
        pred = self.pred if pred is None else np.asarray(pred)
        for q in self.verdict_quantities():
            m, v = self.surr[q.name](np.array([p]))
            total += level_and_chi2(q.y, q.s2, m, v, self.cal, pred, q.level_calibrated, deviance)[2][0]
        return total

    def model_at(self, fit, qname):
        """(m, v) rows (1, C) at the fitted value (continuous when a surrogate exists)."""
        if self.surr is not None and fit.value is not None:
            return self.surr[qname](np.array([fit.value]))
        m, v = self.MV[qname]
        return m[fit.dense_index:fit.dense_index + 1], v[fit.dense_index:fit.dense_index + 1]

    def predict(self, fit, q):
        m, v = self.model_at(fit, q.name)
        logk, vk, _ = level_and_chi2(q.y, q.s2, m, v, self.cal, self.pred, q.level_calibrated)
        return prediction(q, m, v, self.cal, 0, logk[0], vk[0])

    def held_out(self, ys=None):
        """Leave-one-composition-out over the predicted compositions.

        Returns ({quantity: (rel_error (..., H), z (..., H), variance (..., H))}, fitted value per left-out
        composition); variance: the predictive variance of ln Q_h (specimens + seeds + calibration), so that the
        held-out log predictive density is -(z^2 + ln(2 pi variance))/2.
        ys: replicated data {quantity: (B, C)} for the parametric bootstrap (dense-grid fits, no refinement).
        """
        out = {q.name: ([], [], []) for q in self.quantities}
        values = []
        fixed = len(self.P) == 1
        for h in self.pred:
            keep = np.array([i for i in self.pred if i != h])
            hh = np.array([h])
            if ys is None:
                if fixed:
                    f = self.fit()
                elif len(keep) == 0:   # nothing left to fit on: the effect stays at its baseline value
                    f = self._fit_at_baseline()
                else:
                    f = self.fit(keep)
                values.append(f.value)
                for q in self.quantities:
                    m, v = self.model_at(f, q.name)
                    logk, vk, _ = level_and_chi2(q.y, q.s2, m, v, self.cal, hh, q.level_calibrated)
                    pred_log = m[0, h] + logk[0]
                    var = q.s2[h] + v[0, h] + vk[0]
                    out[q.name][0].append(np.exp(pred_log - q.y[h]) - 1.0)
                    out[q.name][1].append((q.y[h] - pred_log) / np.sqrt(var))
                    out[q.name][2].append(var)
                continue
            B = next(iter(ys.values())).shape[0]
            if fixed:
                j = np.zeros(B, dtype=int)
            elif len(keep) == 0:
                j = np.full(B, self._fit_at_baseline().dense_index)
            else:
                j = np.argmin(self.chi2_all(keep, ys), axis=-1)
            values.append(None)
            for q in self.quantities:
                if q.name not in ys:
                    continue
                m, v = self.MV[q.name]
                y = ys[q.name]
                logk, vk, _ = level_and_chi2(y, q.s2, m, v, self.cal, hh, q.level_calibrated)
                pred_log = m[j, h] + logk[np.arange(B), j]
                var = q.s2[h] + v[j, h] + vk[j]
                out[q.name][0].append(np.exp(pred_log - y[:, h]) - 1.0)
                out[q.name][1].append((y[:, h] - pred_log) / np.sqrt(var))
                out[q.name][2].append(var)
        return {k: tuple(np.stack(a, axis=-1) for a in arrays) for k, arrays in out.items() if arrays[0]}, values

    def at_fit(self, ys=None, fit=None):
        """The gap left at the predicted compositions with the parameter fitted to all of them at once (the level
        from the calibration rows only): {quantity: relative error (..., H)}.

        This is the estimate of the gap once the effect is added at its true magnitude. The deviance is minimised,
        so the error of rms(at_fit) against rms at the true value is second order in the parameter's error. The
        leave-one-composition-out error is first order and larger in expectation: each row is predicted from a
        parameter fitted without it. fit: this family's fit() when already made. ys: replicated data
        {quantity: (B, C)}; the fits are then dense-grid fits.
        """
        out = {}
        if ys is None:
            f = self.fit() if fit is None else fit
            for q in self.quantities:
                m, v = self.model_at(f, q.name)
                out[q.name] = relative_error_at(q.y, q.s2, m, v, self.cal, self.pred, q.level_calibrated)
            return out
        B = next(iter(ys.values())).shape[0]
        j = np.zeros(B, dtype=int) if len(self.P) == 1 else np.argmin(self.chi2_all(None, ys), axis=-1)
        for q in self.quantities:
            if q.name not in ys:
                continue
            m, v = self.MV[q.name]
            logk, _, _ = level_and_chi2(ys[q.name], q.s2, m, v, self.cal, self.pred, q.level_calibrated)
            out[q.name] = (np.exp(m[j][:, self.pred] + logk[np.arange(B), j][:, None] - ys[q.name][:, self.pred])
                           - 1.0)
        return out


def profile_interval(fam, fit, delta=1.0):
    """Profile-likelihood interval {p: deviance(p) <= deviance_min + delta} (68 % for delta = 1), by scipy
    brentq; an end that does not cross within the grid is the grid's end."""
    if fit.value is None or fam.surr is None:
        return None
    target = fit.deviance + delta
    g = lambda p: fam._chi2_at(p, None) - target
    lo_b, hi_b = fam.surr["E"].bounds
    ends = []
    for edge in (lo_b, hi_b):
        path = np.linspace(fit.value, edge, 40)
        vals = np.array([g(p) for p in path])
        k = np.nonzero(vals > 0)[0]
        if len(k) == 0:
            ends.append(float(edge))
        else:
            a, b = path[k[0] - 1], path[k[0]]
            ends.append(float(optimize.brentq(g, min(a, b), max(a, b))) if g(a) * g(b) < 0 else float(b))
    return sorted(ends)


def lr_p_value(lr):
    """p-value of the likelihood-ratio statistic of one effect against the baseline (chi2_base - chi2_effect).

    The baseline sits at the edge of the effect's parameter range (an effect is switched on, never negative), so
    under "no effect" the fitted value is the baseline half of the time (LR = 0) and the statistic follows the
    mixture 1/2 chi2_0 + 1/2 chi2_1 (Self and Liang 1987, JASA 82, 605): p = 1/2 P(chi2_1 > LR) for LR > 0.
    """
    if not lr > 1e-12:
        return 1.0
    return float(0.5 * stats.chi2.sf(lr, 1))


def rms(x, axis=-1):
    return np.sqrt(np.mean(np.square(x), axis=axis))


def shape_change_chi2(fam, base, qname="E"):
    """Largest level-free chi2 of ln Q_effect(p) - ln Q_baseline over the grid: can moduli see the effect?"""
    q = next(q for q in fam.quantities if q.name == qname)
    m, v = fam.MV[qname]
    m0, v0 = base.MV[qname]
    d = m - m0[0]
    w = 1.0 / (q.s2 + v0[0])
    chi = (w * d ** 2).sum(axis=1) - (w * d).sum(axis=1) ** 2 / w.sum()
    return chi, d


def residual_shape(cu, y, s2, m0, v0, alpha=ALPHA):
    """Weighted polynomial fits (statsmodels WLS) of the uncalibrated ln(E_exp/E_sim) against Cu content.

    Known variances, so nested models are compared by the chi-square difference; AIC = chi2 + 2 k.
    """
    import statsmodels.api as sm
    x = np.asarray(cu) - np.mean(cu)
    r = np.asarray(y) - np.asarray(m0)
    w = 1.0 / (np.asarray(s2) + np.asarray(v0))
    fits = []
    for deg in range(0, min(2, len(x) - 2) + 1):
        X = np.vander(x, deg + 1, increasing=True)
        res = sm.WLS(r, X, weights=w).fit()
        chi = float((w * res.resid ** 2).sum())
        fits.append(dict(degree=deg, params=[float(p) for p in res.params], chi2=chi, dof=len(x) - deg - 1,
                         p_value=float(stats.chi2.sf(chi, len(x) - deg - 1)) if len(x) - deg - 1 > 0 else 1.0,
                         aic=chi + 2 * (deg + 1)))
    tests = []
    for a, b in zip(fits[:-1], fits[1:]):
        d = a["chi2"] - b["chi2"]
        tests.append(dict(compare=f"degree {b['degree']} vs {a['degree']}", delta_chi2=d,
                          p_value=float(stats.chi2.sf(d, 1))))
    label = "constant"
    if fits[0]["p_value"] < alpha and len(fits) > 1:   # not a constant; curvature when the quadratic term is
        label = "linear trend in Cu"                   # significant (nested chi2 test), else a linear trend
        if len(tests) > 1 and tests[1]["p_value"] < alpha:
            label = "curvature in Cu"
    slope = fits[1]["params"][1] if len(fits) > 1 else 0.0
    return dict(label=label, fits=fits, tests=tests, slope_per_unit_cu=slope,
                best_aic_degree=min(fits, key=lambda f: f["aic"])["degree"],
                note="fits of ln(E_exp/E_sim) before calibration; a constant is absorbed by calibrating E_b")


# --------------------------------------------------------------------------------------------- curves
def curve_features(deflection, force):
    """Level-free shape of a force-deflection curve up to its peak.

    toe: deflection-axis intercept of the line through 20-60 % of the peak force, over the deflection at
         60 % of the peak (0 for a curve through the origin, > 0 for a start-up toe);
    secant_ratio: secant stiffness at the peak over the 20-60 % tangent stiffness (1 = linear to the peak).
    """
    d = np.asarray(deflection, dtype=float)
    f = np.asarray(force, dtype=float)
    k = int(np.argmax(f))
    d, f = d[:k + 1], f[:k + 1]
    fmax = f[-1]
    if fmax <= 0 or len(d) < 3:
        return None
    sel = (f >= 0.2 * fmax) & (f <= 0.6 * fmax)
    if sel.sum() < 2:
        sel = np.arange(len(f)) <= max(2, len(f) // 2)
    slope, intercept = np.polyfit(d[sel], f[sel], 1)
    if slope <= 0:
        return None
    d60 = np.interp(0.6 * fmax, f, d) if np.all(np.diff(f) > 0) else d[sel][-1]
    toe = (-intercept / slope) / d60 if d60 > 0 else 0.0
    secant = fmax / (d[-1] - (-intercept / slope)) if d[-1] > -intercept / slope else slope
    return dict(toe=float(toe), secant_ratio=float(secant / slope), slope=float(slope), peak_force=float(fmax),
                peak_deflection=float(d[-1]))


# ----------------------------------------------------------------------------------------------- main
@dataclass
class Diagnosis:
    verdict: str
    effect: str | None
    parameter: str | None
    value: float | None
    candidates: list
    next_measurement: dict | None
    ranking: list
    gap_before: dict
    gap_after: dict
    per_composition: dict
    absorbed: list
    weak: list
    shape: dict
    tests: dict
    two_effects: dict | None
    curves: dict | None
    calibration: dict
    notes: list = field(default_factory=list)
    effects: list = field(default_factory=list)        # every effect the verdict names (two for two_effects)
    adequacy: dict | None = None                       # the named model's (the baseline's for none/unexplained)
    explained: dict | None = None                      # the share of the held-out gap removed, the residual left
    weights: dict | None = None                        # marginal-likelihood weights of every model
    named_model: str | None = None                     # per_composition key of the named model
    band: dict | None = None                           # what limits the diagnosis, and what more seeds would buy
    outside_rival: dict | None = None                  # the best effect against a mechanism-free trend in Cu
    meaning: str = ""
    leaning: dict | None = None                        # under none: the effect the data lean towards, if any


def _percomp(cu, pred, q):
    return [dict(cu_vol_frac=float(c), E_exp=float(e), E_sim=float(s), E_sim_std=float(sd),
                 residual=float(r), z=float(z)) for c, e, s, sd, r, z in
            zip(cu, q.value, pred["E_sim"], pred["E_sim_std"], pred["residual"], pred["z"])]


def _bootstrap_pair(best, rival, quantities, n_boot, rng):
    """Parametric bootstrap of T = deviance_rival - deviance_best under H0 'rival is true' (at its fitted
    value)."""
    fr = rival.fit()
    ys = {}
    for q in rival.verdict_quantities():
        pr = rival.predict(fr, q)
        mu = np.log(pr["E_sim"])
        cov = np.diag(q.s2 + rival.model_at(fr, q.name)[1][0])
        ys[q.name] = rng.multivariate_normal(mu, cov, size=n_boot)
    t_boot = rival.chi2_all(ys=ys).min(axis=-1) - best.chi2_all(ys=ys).min(axis=-1)
    t_obs = rival.fit(refine=False).deviance - best.fit(refine=False).deviance
    p = float((1 + np.sum(t_boot >= t_obs)) / (n_boot + 1))
    return t_obs, p


def model_families(tables, quantities, cal, pred, infos):
    """The baseline and every effect as ModelFamily, with the largest level-free change of shape of E(Cu) each
    effect can make over its grid (decided from the model and the experiment's variances, not its values)."""
    rho = tables.seed_rho
    base = ModelFamily(tables.baseline, quantities, cal, pred, seed_rho=rho)
    families, shape_max = {}, {}
    for name, table in tables.effects.items():
        families[name] = ModelFamily(table, quantities, cal, pred, baseline_value=float(infos[name].baseline_value),
                                     seed_rho=rho, in_series=in_series(infos, name))
        shape_max[name] = float(shape_change_chi2(families[name], base)[0].max())
    return base, families, shape_max


# A rival without a mechanism: the baseline's ln E tilted linearly in the copper content,
# ln E -> ln E + k (Cu - Cu_cal), strength unchanged; one parameter like every effect, k uniform on TREND_SLOPES'
# range (per unit volume fraction: +-20 is a factor e^1.4 between 62 and 69 vol.%). An effect is confirmed only
# when the data separate it from this trend as they must separate it from every other effect: else an effect
# outside the library that only steepens or flattens E(Cu) would fit as well.
TREND_RIVAL = "a trend outside the library"
BASELINE = "baseline"     # no effect at all, as a candidate of the next measurement (a leaning `none`)
TREND_SLOPES = tuple(float(k) for k in np.linspace(-20.0, 20.0, 9))


def trend_family(tables, quantities, cal, pred):
    """The mechanism-free trend (TREND_RIVAL) as a ModelFamily on the baseline's simulations (every seed tilted
    alike, so the seed scatter is the baseline's)."""
    base = tables.baseline
    k = np.array(TREND_SLOPES)
    tilt = np.exp(k[:, None, None] * (np.asarray(tables.cu) - float(np.mean(tables.cu[cal])))[None, :, None])
    strength = None if base.strength is None else np.repeat(base.strength[:1], len(k), axis=0)
    table = ModelTable(name=TREND_RIVAL, grid=k, E=base.E[:1] * tilt, strength=strength)
    return ModelFamily(table, quantities, cal, pred, baseline_value=0.0, seed_rho=tables.seed_rho)


def absorbed_effects(tables, infos):
    """The effects calibration absorbs: uniform by their physics (scales_uniformly), or uniform on this
    campaign's simulations (ModelTable.uniform: e.g. `size` where the seeds do not resolve its trend in Cu)."""
    return [n for n, t in tables.effects.items() if infos[n].scales_uniformly or t.uniform]


def testable_effects(families, shape_max, absorbed, n_comp):
    """The effects that may be chosen: not absorbed, and able to change the shape of E(Cu) beyond the band at
    some grid value (chi2 above the 95 % point of chi2(C - 1)): the Bonferroni family, fixed before the data's
    values are used."""
    threshold = float(stats.chi2.isf(0.05, n_comp - 1))
    return [n for n in families if n not in absorbed and shape_max[n] > threshold], threshold


def gap_rule(base, families, testable, alpha=ALPHA, ys=None):
    """"There is a gap": the omnibus chi2 of the baseline at alpha/2, or a testable effect's likelihood-ratio
    test against it at alpha/(2 n), n = len(testable) (family-wise error under "no gap" <= alpha).

    ys: replicated data {quantity: (B, C)} (vectorised: the false-alarm rate of the rule on B experiments
    drawn from the baseline); returns arrays then. Dense-grid fits (no refinement) for replicates."""
    dof = len(base.pred) * len(base.verdict_quantities())
    if ys is None:
        fb = base.fit()
        chi_base, dev_base = fb.chi2, fb.deviance
        lr = {n: dev_base - families[n].fit().deviance for n in testable}
        p_lr = {n: lr_p_value(v) for n, v in lr.items()}
    else:
        chi_base = base.chi2_all(ys=ys, deviance=False)[..., 0]
        dev_base = base.chi2_all(ys=ys)[..., 0]
        lr = {n: dev_base - families[n].chi2_all(ys=ys).min(axis=-1) for n in testable}
        p_lr = {n: np.where(v > 1e-12, 0.5 * stats.chi2.sf(np.maximum(v, 0.0), 1), 1.0) for n, v in lr.items()}
    p_gap = stats.chi2.sf(chi_base, dof)
    alpha_effect = 0.5 * alpha / max(len(testable), 1)
    omnibus = p_gap < 0.5 * alpha
    lr_sig = {n: p < alpha_effect for n, p in p_lr.items()}
    significant = omnibus
    for v in lr_sig.values():
        significant = significant | v
    return dict(chi2=chi_base, dof=dof, p_value=p_gap, omnibus_significant=omnibus, significant=significant,
                alpha_effect=alpha_effect, lr=lr, p_lr=p_lr, lr_significant=lr_sig)


def clopper_pearson(k, n, level=0.95):
    """Exact binomial interval of k successes in n trials."""
    a = 0.5 * (1 - level)
    lo = float(stats.beta.ppf(a, k, n - k + 1)) if k > 0 else 0.0
    hi = float(stats.beta.ppf(1 - a, k + 1, n - k)) if k < n else 1.0
    return lo, hi


def false_alarm_rate(experiment, campaign_spec, tables, infos, cal_rows, n=5000, seed=2024, alpha=ALPHA):
    """The gap rule on n experiments drawn from the calibrated baseline within its band (the experiment's
    specimen variances, the simulator's seed scatter): how often it says "gap" when there is none, with the
    Clopper-Pearson 95 % interval. Vectorised: one pass of every family over the n replicates."""
    C = len(experiment.compositions)
    cal = np.array(sorted(cal_rows))
    pred = np.array([i for i in range(C) if i not in set(cal_rows)])
    quantities = quantities_from_experiment(experiment, campaign_spec.calibrate)
    if tables.baseline.strength is None:
        quantities = [q for q in quantities if q.name == "E"]
    base, families, shape_max = model_families(tables, quantities, cal, pred, infos)
    testable, _ = testable_effects(families, shape_max, absorbed_effects(tables, infos), C)
    ys = ev.replicate(base, base.fit(), n, np.random.default_rng(seed))
    fired = int(np.sum(gap_rule(base, families, testable, alpha, ys)["significant"]))
    lo, hi = clopper_pearson(fired, n)
    return dict(n=int(n), fired=fired, rate=fired / n, ci95=[lo, hi], alpha=alpha,
                consistent=bool(lo <= alpha), testable=testable)


BAYES_FACTOR_SEPARATE = 10.0   # the named effect's marginal likelihood must exceed each rival's this many times


def _unseparated_rivals(better, families, quantities, n_boot, rng):
    """The best effect's rivals that the data do not separate from it: the parametric bootstrap under "the rival
    is true" gives p >= ALPHA_SEPARATE, or the marginal likelihoods' ratio (Bayes factor, uniform priors on the
    parameters' grids) is below BAYES_FACTOR_SEPARATE (Jeffreys: weaker than "strong" evidence)."""
    best = better[0]
    separation, rivals = [], []
    ml_best = ev.log_marginal(families[best])
    for r in better[1:]:
        t_obs, p = _bootstrap_pair(families[best], families[r], quantities, n_boot, rng)
        bf = float(np.exp(min(ml_best - ev.log_marginal(families[r]), 700.0)))
        separated = p < ALPHA_SEPARATE and bf >= BAYES_FACTOR_SEPARATE
        separation.append(dict(best=best, rival=r, delta_chi2=t_obs, p_value=p, bayes_factor=bf,
                               separated=bool(separated)))
        if not separated:
            rivals.append(r)
    return rivals, separation


def outside_rival(trend, best=None, quantities=None, n_boot=0, rng=None):
    """The mechanism-free trend's fit and held-out error; with `best` (an effect family), whether the data
    separate the best effect from it (the same test as for a library rival: bootstrap p < ALPHA_SEPARATE under
    "the trend is true" and a Bayes factor >= BAYES_FACTOR_SEPARATE), and whether they separate the trend from
    the best effect the other way round (under "the best effect is true", the Bayes factor inverted): then the
    outside trend describes the data better than anything the library has."""
    ft = trend.fit()
    ho, _ = trend.held_out()
    out = dict(rival=TREND_RIVAL, slope_per_unit_cu=ft.value, chi2=ft.chi2, heldout_rms_E=float(rms(ho["E"][0])),
               meaning="ln E of the baseline tilted by k (Cu - Cu_cal), strength unchanged: what an effect outside "
                       "the library that only changes how E rises with Cu would give")
    if best is not None:
        t_obs, p = _bootstrap_pair(best, trend, quantities, n_boot, rng)
        bf = float(np.exp(min(ev.log_marginal(best) - ev.log_marginal(trend), 700.0)))
        t_rev, p_rev = _bootstrap_pair(trend, best, quantities, n_boot, rng)
        out.update(best=best.name, delta_chi2=t_obs, p_value=p, bayes_factor=bf,
                   separated=bool(p < ALPHA_SEPARATE and bf >= BAYES_FACTOR_SEPARATE),
                   p_value_trend_better=p_rev,
                   trend_better=bool(p_rev < ALPHA_SEPARATE and 1.0 / max(bf, 1e-300) >= BAYES_FACTOR_SEPARATE))
    return out


@dataclass(frozen=True)
class Resampling:
    """The diagnosis' significance level, its bootstrap draws and their random seed."""
    alpha: float = ALPHA
    n_boot: int = N_BOOT
    seed: int = 12345


def diagnose(experiment, campaign_spec, tables, infos, cal_rows, resampling: Resampling | None = None,
             curve_sims=None):
    """The whole inference on prepared simulation tables. Returns a Diagnosis (JSON-ready via asdict)."""
    resampling = resampling or Resampling()
    alpha, n_boot = resampling.alpha, resampling.n_boot
    rng = np.random.default_rng(resampling.seed)
    comps = experiment.compositions
    C = len(comps)
    cal = np.array(sorted(cal_rows))
    pred = np.array([i for i in range(C) if i not in set(cal_rows)])
    cu = np.array([c.cu_vol_frac for c in comps])
    quantities = quantities_from_experiment(experiment, campaign_spec.calibrate)
    notes = []
    if tables.baseline.strength is None:
        quantities = [q for q in quantities if q.name == "E"]
        if experiment.has_strength:
            notes.append("strength given but the simulator returned none: strength not used")
    elif experiment.has_strength and "sigma_b" not in campaign_spec.calibrate:
        notes.append('strength given but "sigma_b" not in calibrate: its level is uncalibrated, so strength '
                     "is reported but not used for the verdict")
    Eq = quantities[0]
    notes.extend(tables.notes)

    base, families, shape_max = model_families(tables, quantities, cal, pred, infos)
    vq = base.verdict_quantities()
    fb = base.fit()
    base_pred = {q.name: base.predict(fb, q) for q in base.quantities}
    base_ho, _ = base.held_out()
    base_ho_chi2 = float(ev.heldout_chi2(base_ho, vq))
    base_lpd = float(ev.heldout_lpd(base_ho, vq))
    uniform_names = absorbed_effects(tables, infos)
    testable, threshold_shape = testable_effects(families, shape_max, uniform_names, C)
    gap = gap_rule(base, families, testable, alpha)
    gap_significant = bool(gap["significant"])

    m0, v0 = base.MV["E"]
    shape = residual_shape(cu, Eq.y, Eq.s2, m0[0], v0[0], alpha)

    rows, absorbed, weak, fits, hos = [], [], [], {}, {}
    for name, fam in families.items():
        info = infos[name]
        f = fits[name] = fam.fit()
        ho, ho_values = fam.held_out()
        hos[name] = ho
        shape_chi, _ = shape_change_chi2(fam, base)
        identifiable = name not in uniform_names
        m_fit, v_fit = fam.model_at(f, "E")
        d_fit = m_fit[0] - m0[0]
        level_fit = float(np.exp(level_and_chi2(Eq.y, Eq.s2, m_fit, v_fit, cal, pred)[0][0]))
        exponent = int(getattr(info, "level_exponent", 0))
        w = 1.0 / (Eq.s2 + v0[0])
        shape_at_fit = float((w * d_fit ** 2).sum() - (w * d_fit).sum() ** 2 / w.sum())
        lr = fb.deviance - f.deviance
        p_lr = lr_p_value(lr)
        lpd = float(ev.heldout_lpd(ho, fam.verdict_quantities()))
        row = dict(effect=name, parameter=info.parameter, unit=info.unit, value=f.value,
                   value_interval68=profile_interval(fam, f),
                   at_grid_end=bool(f.value is not None and f.value != float(info.baseline_value)
                                    and f.value in (float(min(info.grid)), float(max(info.grid)))),
                   value_physical=None if f.value is None else float(f.value * level_fit ** exponent),
                   level_at_fit=level_fit, level_exponent=exponent,
                   baseline_value=float(info.baseline_value), chi2=f.chi2, deviance=f.deviance, lr_stat=lr,
                   p_value=p_lr,
                   heldout_rms_E_before=float(rms(base_ho["E"][0])), heldout_rms_E_after=float(rms(ho["E"][0])),
                   rms_E_after=float(rms(fam.at_fit(fit=f)["E"])),
                   heldout_chi2_before=base_ho_chi2,
                   heldout_chi2_after=float(ev.heldout_chi2(ho, fam.verdict_quantities())),
                   heldout_lpd_before=base_lpd, heldout_lpd_after=lpd,
                   heldout_values=[None if v is None else float(v) for v in ho_values],
                   identifiable=bool(identifiable), scales_uniformly=bool(not identifiable),
                   max_shape_chi2=float(shape_chi.max()), shape_chi2_at_fit=shape_at_fit,
                   E_ratio_at_fit=[float(x) for x in np.exp(d_fit)])
        if "strength" in ho and "strength" in base_ho:
            row["heldout_rms_strength_before"] = float(rms(base_ho["strength"][0]))
            row["heldout_rms_strength_after"] = float(rms(ho["strength"][0]))
        pooled = np.concatenate([ho[q.name][0] for q in fam.verdict_quantities()])
        row["heldout_rms_pooled_after"] = float(rms(pooled))
        row["weak"] = bool(identifiable and name not in testable)
        row["lr_significant"] = bool(name in testable and gap["lr_significant"].get(name, False))
        # prediction, not fit alone: the held-out log predictive density must improve on the baseline's (a
        # model that widens its own band lowers chi2 but pays for the band in the density)
        row["heldout_better"] = bool(lpd > base_lpd)
        if not identifiable:
            why = ("(scales_uniformly)" if info.scales_uniformly else
                   "on this campaign's simulations")
            note = tables.effects[name].note
            absorbed.append(dict(effect=name, reason="not identifiable from moduli alone: calibration absorbs "
                                                     f"it; it changes every composition by the same factor {why}"
                                                     + (f" ({note})" if note else ""),
                                 separating_measurement=info.separating_measurement))
        elif row["weak"]:
            weak.append(dict(effect=name, reason=f"weakly identifiable from these moduli: even at its largest "
                                                 f"grid value it changes the shape of E(Cu) by chi2 "
                                                 f"{shape_chi.max():.2f}, below the {threshold_shape:.2f} the band "
                                                 f"resolves; not tested, so never chosen",
                             separating_measurement=info.separating_measurement))
        rows.append(row)
    for r in rows:
        r["significantly_better"] = bool(gap_significant and r["lr_significant"] and r["heldout_better"])
    # ranked by prediction: the held-out log predictive density, significant effects first
    rows.sort(key=lambda r: (not r["significantly_better"], not r["identifiable"], -r["heldout_lpd_after"]))
    for rank, r in enumerate(rows, 1):
        r["rank"] = rank

    better = [r["effect"] for r in rows if r["significantly_better"]]
    separation, adequacies = [], {}
    candidates = []
    if better:
        for name in better:
            adequacies[name] = ev.adequacy(families[name], fits[name], hos[name], rng)
        rivals, separation = _unseparated_rivals(better, families, quantities, n_boot, rng)
        candidates = [better[0]] + [r for r in rivals if adequacies[r]["adequate"]]
    adequacy_best = adequacies.get(better[0]) if better else None
    trend = trend_family(tables, quantities, cal, pred)
    rival_outside = None
    if better and adequacy_best["adequate"]:     # its own random stream: the other draws stay as they were
        rival_outside = outside_rival(trend, families[better[0]], quantities, n_boot,
                                      np.random.default_rng([resampling.seed, 1]))
    elif gap_significant:
        rival_outside = outside_rival(trend)
    pair = None
    trend_better = bool((rival_outside or {}).get("trend_better", False))
    if gap_significant and len(pred) >= 3 and (adequacy_best is None or not adequacy_best["adequate"]
                                               or trend_better):
        ref = (families[better[0]], fits[better[0]], ev.heldout_lpd(hos[better[0]], vq)) if better else (
            base, fb, base_lpd)
        pair = _best_pair(families, testable, base, quantities, cal, pred, ref, alpha, rng)
        single_adequate = adequacy_best is not None and adequacy_best["adequate"]
        if pair is not None:
            pair["fitted_because"] = "trend_better" if single_adequate else "no_adequate_single"
        if ev.pair_fits(pair):
            # a pair is named only when the data separate it from the trend as a named single effect must be
            # (whether the trend beat an adequate single effect or no single effect is adequate)
            vs_trend = outside_rival(trend, pair["family"], quantities, n_boot,
                                     np.random.default_rng([resampling.seed, 2]))
            pair["outside_separated"] = bool(vs_trend.get("separated", False))
            pair["versus_trend"] = dict(p_value=vs_trend.get("p_value"), bayes_factor=vs_trend.get("bayes_factor"),
                                        alpha=ALPHA_SEPARATE, bayes_factor_needed=BAYES_FACTOR_SEPARATE)
    verdict, named = ev.decide(gap_significant, better, candidates, adequacy_best, pair,
                               outside_separated=(rival_outside or {}).get("separated", True),
                               outside_better=trend_better)
    chosen = named[0] if named and verdict != "two_effects" else None     # the one effect a verdict names

    # --- gap before / after with a parametric bootstrap over specimens and seeds: replicated experiments drawn
    # from the best description of the data (the chosen model at its fitted value, else the baseline), each
    # diagnosed again (refit, held out), give the sampling distribution of the two held-out RMS errors
    named_fam = (pair["family"] if verdict == "two_effects" else families.get(chosen)) if named else None
    gen = named_fam if named_fam is not None else base
    fgen = gen.fit()
    ys = ev.replicate(gen, fgen, n_boot, rng, base.quantities)
    b_ho, _ = base.held_out(ys)
    gap_before = gap_summary({k: v[0] for k, v in base_ho.items()}, {k: v[0] for k, v in b_ho.items()},
                              GAP_BEFORE_METHOD)
    per = {"baseline": _percomp(cu, base_pred["E"], Eq)}
    key = "+".join(named) if verdict == "two_effects" else chosen
    if named_fam is not None:
        n_ho, _ = named_fam.held_out()
        after_boot = named_fam.at_fit(ys)
        gap_after = gap_summary(named_fam.at_fit(fit=fgen), after_boot, GAP_AFTER_METHOD,
                                 loco={k: v[0] for k, v in n_ho.items()},
                                 error_boot=error_at_generator(named_fam, fgen, ys, after_boot))
        per[key] = _percomp(cu, named_fam.predict(fgen, Eq), Eq)
        if "strength" in base_pred and "strength" in named_fam.MV:
            per["baseline_strength"] = _percomp(cu, base_pred["strength"], quantities[1])
            per[key + "_strength"] = _percomp(cu, named_fam.predict(fgen, quantities[1]), quantities[1])
        m_n, v_n = named_fam.model_at(fgen, "E")
        residual_after = residual_shape(cu, Eq.y, Eq.s2, m_n[0], v_n[0], alpha)
    else:
        gap_after = dict(gap_before)
        residual_after = shape
        if "strength" in base_pred:
            per["baseline_strength"] = _percomp(cu, base_pred["strength"], quantities[1])
    for q in base.quantities:
        for i, row in enumerate(per["baseline" if q.name == "E" else "baseline_strength"]):
            row["role"] = "calibration" if i in set(cal_rows) else "predicted"

    # --- adequacy of the model the verdict names (the baseline's for none / unexplained)
    if verdict == "two_effects":
        adequacy_named = pair["adequacy"]
    elif chosen is not None:
        adequacy_named = adequacies[chosen]
    else:
        adequacy_named = ev.adequacy(base, fb, base_ho, rng)
    if verdict == "ambiguous":     # each candidate's own interval, from replicates of its own fitted model
        candidate_rng = np.random.default_rng([resampling.seed, 3])
        for r in rows:
            if r["effect"] in candidates:
                r.update(candidate_true_gap(families[r["effect"]], fits[r["effect"]], base.quantities, n_boot,
                                            candidate_rng) if r["effect"] != chosen else
                         {k: gap_after["E"].get(k) for k in ("true_gap_std", "true_gap_ci68")})
    g_before, g_after = gap_before["E"]["rms"], gap_after["E"]["rms"]
    explained = dict(heldout_rms_before=g_before, heldout_rms_after=g_after,
                     fraction_removed=float(1.0 - g_after / g_before) if g_before > 0 else 0.0,
                     heldout_chi2_before=base_ho_chi2, heldout_chi2_after=adequacy_named["heldout_chi2"],
                     residual_shape=residual_after["label"], residual_slope_per_unit_cu=residual_after[
                         "slope_per_unit_cu"], residual_fits=residual_after["fits"])
    names_for_weights = [n for n in families if n not in uniform_names]
    weighed = dict(families)
    if pair is not None:
        weighed[pair["family"].name] = pair["family"]
        names_for_weights.append(pair["family"].name)
    weighed[TREND_RIVAL] = trend
    names_for_weights.append(TREND_RIVAL)
    weights = ev.model_weights(base, weighed, names_for_weights)
    weights["absorbed_not_weighed"] = [n for n in families if n in uniform_names]
    pair_names = [r["effect"] for r in rows if r["significantly_better"]][:4]
    band = band_report(base, families, Eq, RowRoles(cu, cal, pred), len(tables.seeds), fits,
                       [(a, b) for i, a in enumerate(pair_names) for b in pair_names[i + 1:]])

    two = None
    if pair is not None:
        two = {k: v for k, v in pair.items() if k != "family"}
    leaning = leaning_effect(verdict, rows, weights["weights"], testable, alpha, gap["alpha_effect"])
    nxt = None
    if verdict == "ambiguous":
        nxt = next_measurement(candidates, families, rows, infos, Eq, tables, curve_sims)
    elif leaning is not None:
        nxt = next_measurement([leaning["effect"]], families, rows, infos, Eq, tables, curve_sims)
        nxt["versus_baseline"] = True
    if nxt is not None and any(q.name == "strength" for q in base.verdict_quantities()):
        nxt["strength_given"] = True          # a measurement the file already holds is not the next one
        nxt["summary"] += STRENGTH_GIVEN
    if verdict == "unexplained":
        notes.append("the baseline leaves a significant gap and no effect of the library (alone or in pairs) "
                     "closes a significant part of it: verdict unexplained")
        if len(pred) < 2:
            notes.append("only one predicted row: no effect can be judged on a held-out row (each would be fitted "
                         "to the row it predicts), so the cause may still be in the library; measure two or more "
                         "compositions besides the calibration one")
        if ev.pair_fits(pair) and not pair.get("outside_separated", True):
            vt = pair.get("versus_trend") or {}
            notes.append(f"the pair {' + '.join(pair['pair'])} would close it, but the data do not separate it from "
                         f"a trend in Cu without a mechanism (bootstrap p = {vt.get('p_value', float('nan')):.2g}, "
                         f"Bayes factor {vt.get('bayes_factor', float('nan')):.3g}): not named")
    info = infos.get(chosen) if chosen else None
    calib = dict(calibrate_at=[float(cu[i]) for i in cal], calibrate=list(campaign_spec.calibrate),
                 E_level_factor=float(np.exp(level_and_chi2(Eq.y, Eq.s2, m0, v0, cal, pred)[0][0])),
                 note="E_sim = factor x mean over seeds of the simulated modulus (E proportional to E_b in the "
                      "static linear path, so the factor is the E_b correction)")
    tests = dict(gap=dict(chi2=float(gap["chi2"]), dof=gap["dof"], p_value=float(gap["p_value"]),
                          significant=gap_significant, alpha=alpha, omnibus_alpha=0.5 * alpha,
                          omnibus_significant=bool(gap["omnibus_significant"]),
                          by_effect_lr=bool(gap_significant and not gap["omnibus_significant"]),
                          rule="omnibus chi2 p < alpha/2, or a testable effect's LR p < alpha/(2 n) (n testable "
                               "effects: not uniform and not weak; LR p from the boundary mixture)"),
                 effect_alpha=gap["alpha_effect"], testable_effects=testable, separation=separation,
                 separation_alpha=ALPHA_SEPARATE, bayes_factor_separate=BAYES_FACTOR_SEPARATE,
                 heldout_chi2_baseline=base_ho_chi2,
                 heldout_lpd_baseline=base_lpd, adequacy_of_candidates=adequacies)
    return Diagnosis(
        verdict=verdict, effect=chosen, parameter=info.parameter if info else None,
        value=next((r["value"] for r in rows if r["effect"] == chosen), None),
        candidates=candidates if verdict == "ambiguous" else list(named),
        next_measurement=nxt, ranking=rows, gap_before=gap_before, gap_after=gap_after, per_composition=per,
        absorbed=absorbed, weak=weak, shape=shape, tests=tests,
        two_effects=two, curves=None, calibration=calib, notes=notes, effects=list(named),
        adequacy=adequacy_named, explained=explained, weights=weights, named_model=key, outside_rival=rival_outside,
        meaning=ev.VERDICT_MEANING["effect" if verdict in families else verdict], band=band, leaning=leaning)


def leaning_effect(verdict, rows, weights, testable, alpha, alpha_effect):
    """Under a `none` verdict, the effect the data lean towards without reaching significance: an identifiable
    effect (testable, or weak: never chosen because its shape is small against the band) whose likelihood-ratio
    p is below alpha on its own (not below the family's alpha_effect, which "there is a gap" needs), whose
    held-out predictive density beats the baseline's, and whose weight is the largest of every model weighed
    (the baseline, the trend outside the library, "none of these" and the pair included). A hint for the next
    measurement, never a verdict. None when there is no such effect."""
    if verdict != "none" or not weights:
        return None
    lean = [r for r in rows if r["identifiable"] and r["p_value"] < alpha and r["heldout_better"]]
    if not lean:
        return None
    top = max(lean, key=lambda r: weights.get(r["effect"], 0.0))
    w = float(weights.get(top["effect"], 0.0))
    if w < max(weights.values()):
        return None
    return dict(effect=top["effect"], parameter=top["parameter"], value=top["value"], weight=w,
                baseline_weight=float(weights.get("baseline", 0.0)), p_value=top["p_value"],
                p_needed=float(alpha_effect), weak=bool(top["effect"] not in testable),
                at_grid_end=bool(top["at_grid_end"]),
                heldout_rms_E_before=top["heldout_rms_E_before"], heldout_rms_E_after=top["heldout_rms_E_after"],
                rms_E_after=top["rms_E_after"],
                meaning="not significant after the correction for the several effects tested"
                        + (" (and weak: its largest change of shape is small against the band, so it is never "
                           "tested for the verdict)" if top["effect"] not in testable else "")
                        + ": the data lean towards this effect but do not show it; the next measurement says what "
                          "would")


def gap_summary(rel, rel_boot, method, loco=None, error_boot=None):
    """{quantity: rms, std and 68 % interval over repeats of the experiment (the bootstrap's replicated errors),
    per composition} of relative errors rel {quantity: (H,)}; loco {quantity: (H,)}: the same model's
    leave-one-composition-out errors; error_boot {quantity: (B,)}: the replicates' estimate minus their gap at the
    generating value, which gives the interval of the gap at the effect's true magnitude."""
    out = {}
    for name, r in rel.items():
        out[name] = dict(rms=float(rms(r)), std=None, ci68=[None, None], per_composition=[float(x) for x in r])
        if name in rel_boot:
            boot = rms(rel_boot[name])
            out[name].update(std=float(np.std(boot, ddof=1)),
                             ci68=[float(np.percentile(boot, 16)), float(np.percentile(boot, 84))])
        if loco is not None and name in loco:
            out[name].update(rms_leave_one_out=float(rms(loco[name])),
                             per_composition_leave_one_out=[float(x) for x in loco[name]])
        if error_boot is not None and name in error_boot:
            out[name].update(true_gap_interval(float(rms(r)), error_boot[name]))
    out["method"] = method + ("; std and 68 % interval over repeats of the experiment: parametric bootstrap, "
                              "experiments replicated from the chosen model within the specimen and seed scatter "
                              "and diagnosed again" + ("; true_gap_ci68: the interval of the gap at the effect's "
                                                       "true magnitude, from the estimate's error in those "
                                                       "replicates, whose true value is the fitted one"
                                                       if error_boot is not None else ""))
    return out


def true_gap_interval(gap, error):
    """The gap at the effect's true magnitude, G_true = G_hat - e, from the estimate G_hat and its errors e (B,) in
    replicates of known truth: {true_gap_std, true_gap_ci68}."""
    return dict(true_gap_std=float(np.std(error, ddof=1)),
                true_gap_ci68=[max(gap - float(np.percentile(error, 84)), 0.0),
                               max(gap - float(np.percentile(error, 16)), 0.0)])


def candidate_true_gap(fam, fit, quantities, n_boot, rng):
    """The interval of the gap at a candidate's true magnitude (the candidate taken as the truth), for the
    candidates of an ambiguous verdict: its own replicates, its own fit."""
    ys = ev.replicate(fam, fit, n_boot, rng, quantities)
    after_boot = fam.at_fit(ys)
    e = error_at_generator(fam, fit, ys, after_boot)
    return true_gap_interval(float(rms(fam.at_fit(fit=fit)["E"])), e["E"])


def error_at_generator(fam, fit, ys, rel_boot):
    """{quantity: (B,)} rms(at_fit) - rms at the generating value `fit` of replicated data ys drawn from fam at
    fit: the error of the gap after as an estimate of the gap at the true value."""
    out = {}
    for q in fam.quantities:
        if q.name not in ys or q.name not in rel_boot:
            continue
        m, v = fam.model_at(fit, q.name)
        at_true = rms(relative_error_at(ys[q.name], q.s2, m, v, fam.cal, fam.pred, q.level_calibrated))
        out[q.name] = rms(rel_boot[q.name]) - at_true
    return out


GAP_BEFORE_METHOD = ("RMS relative error (E_sim/E_exp - 1) of the baseline over the predicted compositions, the "
                     "level calibrated at the calibration compositions only")
GAP_AFTER_METHOD = ("RMS relative error (E_sim/E_exp - 1) over the predicted compositions with the named model's "
                    "parameter fitted to them and the level calibrated at the calibration compositions only: the "
                    "gap left once the effect is added at its magnitude (its error against the gap at the true "
                    "magnitude is second order in the parameter's error); rms_leave_one_out: each predicted "
                    "composition from a parameter fitted without it, the predictive figure that the ranking and "
                    "the adequacy test use")


BAND_SEEDS = (3, 5, 10, 20)
BAND_SPECIMENS_FACTOR = (1, 2)
BAND_BEAM_FACTORS = (1.5, 2.0)     # beams this many times the campaign's in every dimension
# the seed variance of ln E falls as volume^-a: a = 1 when regions of a fixed size average out independently.
# Measured on the default beam (bench/gap_band_scale.py, 16 seeds at 3 compositions): a = 0.91 +- 0.14 from 1x to
# 2x, but 1.5x and 2x scatter alike (2.2 % per seed), so one step of the law is good to about 30 % in sd
SEED_VARIANCE_VOLUME_EXPONENT = 1.0


@dataclass(frozen=True, eq=False)
class RowRoles:
    """The experiment's rows: their copper fractions, and which rows calibrate and which are predicted."""
    cu: np.ndarray
    cal: np.ndarray
    pred: np.ndarray


def band_report(base, families, q, rows: RowRoles, n_seed, fits, pairs):
    """The band of E per row (specimens, packing seeds, calibration) and what more seeds, specimens or a larger
    beam would buy: the seed part scales as 1/S and as (beam volume)^-a (SEED_VARIANCE_VOLUME_EXPONENT), the
    specimen part as 1/n, and the calibrated level's variance 1 / sum_cal 1/(s_c^2 + v_c) with them. For every
    pair of significant effects, the separating chi2 of their level-free predictions at their fitted values,
    sum_h (Delta_h)^2 / (s_h^2 + v_a,h + v_b,h) over the predicted rows, at S seeds and f x the experiment's
    specimens, and at the campaign's seeds on a beam lambda x larger in every dimension (> chi2_1(0.95) = 3.84: the
    campaign can tell them apart at 5 %)."""
    cu, cal, pred = rows.cu, rows.cal, rows.pred
    m0, v0 = base.MV["E"]
    _, vk, _ = level_and_chi2(q.y, q.s2, m0, v0, cal, pred)
    rows = [dict(cu_vol_frac=float(cu[i]), role="calibration" if i in set(cal) else "predicted",
                 specimen_sd=float(np.sqrt(q.s2[i])), seed_sd=float(np.sqrt(v0[0, i])),
                 total_sd=float(np.sqrt(q.s2[i] + v0[0, i] + (vk[0] if i in set(pred) else 0.0))))
            for i in range(len(cu))]

    def band_sd(seed_factor, specimens_factor):
        """Mean band of a predicted row with the seed variance x seed_factor, the specimens x specimens_factor."""
        s2, v = q.s2 / specimens_factor, v0[0] * seed_factor
        var_level = 1.0 / np.sum(1.0 / (s2[cal] + v[cal]))
        return float(np.mean(np.sqrt(s2[pred] + v[pred] + var_level)))

    def volume_factor(lam):
        return lam ** (-3.0 * SEED_VARIANCE_VOLUME_EXPONENT)
    seeds_table = [dict(seeds=S, specimens_factor=f, band_sd_mean=band_sd(n_seed / S, f))
                   for S in BAND_SEEDS for f in BAND_SPECIMENS_FACTOR]
    beam_table = [dict(beam_factor=lam, seeds=n_seed, particles_factor=lam ** 3,
                       band_sd_mean=band_sd(volume_factor(lam), 1)) for lam in BAND_BEAM_FACTORS]
    separation = []
    for a, b in pairs:
        ma, va = families[a].model_at(fits[a], "E")
        mb, vb = families[b].model_at(fits[b], "E")
        d = (ma[0] - mb[0]) - np.mean(ma[0][cal] - mb[0][cal])

        def chi2(seed_factor, specimens_factor):
            var = q.s2[pred] / specimens_factor + (va[0][pred] + vb[0][pred]) * seed_factor
            return float(np.sum(d[pred] ** 2 / var))
        out = [dict(seeds=S, specimens_factor=f, chi2=chi2(n_seed / S, f))
               for S in BAND_SEEDS for f in BAND_SPECIMENS_FACTOR]
        by_beam = [dict(beam_factor=lam, seeds=n_seed, chi2=chi2(volume_factor(lam), 1)) for lam in BAND_BEAM_FACTORS]
        separation.append(dict(pair=[a, b], level_free_difference=[float(x) for x in d], by_campaign=out,
                               by_beam=by_beam,
                               separable_at=next((dict(seeds=o["seeds"], specimens_factor=o["specimens_factor"])
                                                  for o in out if o["chi2"] > 3.84), None),
                               separable_with_beam=next((o["beam_factor"] for o in by_beam if o["chi2"] > 3.84),
                                                        None)))
    corr = seed_correlation(base.surr["E"].logQ[0]) if base.surr is not None else None
    return dict(rows=rows, seeds=n_seed, by_campaign=seeds_table, by_beam=beam_table, separation=separation,
                seed_correlation=corr, seed_variance_volume_exponent=SEED_VARIANCE_VOLUME_EXPONENT,
                note="the seed part of the band scales as 1/seeds (choose them with CAMPAIGN.json \"seeds\") and as "
                     f"(beam volume)^-{SEED_VARIANCE_VOLUME_EXPONENT:g} (a beam lambda x larger in every dimension, "
                     "CAMPAIGN.json \"scale\": about lambda^3 x the particles and the time per solve, and a "
                     "smaller size bias), the specimen part as 1/specimens")


SEED_RHO_LEVEL = 0.01         # a seed correlation enters the band only beyond this two-sided permutation level
SEED_RHO_PERMUTATIONS = 4000
SEED_RHO_MAX = 0.9            # at most this share of the seed variance is taken as shared by every row


def _pooled_rho(r):
    """Mean over the pairs of rows of the correlation of their (centred) seed deviations; r: (..., C, S)."""
    z = r / np.linalg.norm(r, axis=-1, keepdims=True)
    c = z @ np.swapaxes(z, -1, -2)
    iu = np.triu_indices(r.shape[-2], 1)
    return c[..., iu[0], iu[1]].mean(axis=-1)


def seed_correlation(lnq):
    """The pooled correlation of the packing seeds' deviations across rows (lnq: (C, S) of ln Q): a seed draws
    the same random stream at every composition, so its packings could be alike across them.

    rho: the mean over the C(C-1)/2 pairs of rows of the correlation of their seed deviations. Its distribution
    for independent seeds comes from permuting the seeds within each row (exact for exchangeable seeds; skewed,
    bounded below by about -1/(C-1)); resolution: its standard deviation. rho_in_covariance: rho soft-thresholded
    at that null's two-sided SEED_RHO_LEVEL quantiles (rho - q_hi above q_hi, rho - q_lo below q_lo, else 0; at most
    SEED_RHO_MAX): what the seeds show beyond their own noise, never more."""
    lnq = np.asarray(lnq, dtype=float)
    r = lnq - lnq.mean(axis=1, keepdims=True)
    C, S = r.shape
    if S < 3 or C < 2 or np.any(np.linalg.norm(r, axis=1) == 0):
        return None
    rho = float(_pooled_rho(r))
    rng = np.random.default_rng(0)
    order = np.argsort(rng.random((SEED_RHO_PERMUTATIONS, C, S)), axis=-1)
    null = _pooled_rho(np.take_along_axis(np.broadcast_to(r, order.shape), order, axis=-1))
    lo, hi = np.quantile(null, [0.5 * SEED_RHO_LEVEL, 1 - 0.5 * SEED_RHO_LEVEL])
    used = rho - hi if rho > hi else (rho - lo if rho < lo else 0.0)
    used = float(np.clip(used, -SEED_RHO_MAX, SEED_RHO_MAX))
    return dict(rho=rho, resolution=float(null.std()), null_interval=[float(lo), float(hi)],
                consistent_with_independent=bool(lo <= rho <= hi), rho_in_covariance=used,
                note="pooled over the pairs of rows of the baseline's seeds, against seeds permuted within each row "
                     f"(two-sided level {SEED_RHO_LEVEL}); in the band as a seed part shared by every row, which the "
                     "calibrated level absorbs: the band's seed variance x (1 - rho_in_covariance)")


def seed_rho(baseline):
    """{quantity: rho_in_covariance} of a baseline ModelTable's seeds (E, and strength when simulated)."""
    out = {}
    for name, Q in (("E", baseline.E), ("strength", baseline.strength)):
        if Q is not None:
            c = seed_correlation(np.log(np.asarray(Q, dtype=float)[0]))
            out[name] = 0.0 if c is None else c["rho_in_covariance"]
    return out


def unshared_seed_fraction(rho, level_calibrated):
    """The share of the seed variance that enters the calibrated band. With seed deviations correlated rho across
    rows (equal seed sds), cov = (1 - rho) v I + rho v 11^T; the second part moves every row alike, and a level
    calibrated with a flat prior absorbs it exactly, so the band is that of independent seeds of variance
    (1 - rho) v. An uncalibrated level keeps the whole variance (the shared part then is not absorbed)."""
    return 1.0 - float(rho) if level_calibrated else 1.0


def _best_pair(families, testable, base, quantities, cal, pred, ref, alpha, rng):
    """The best pair of testable effects (ln Q additive: the single-effect surrogates combined on a 2-D grid)
    against `ref` = (family, fit, held-out LPD) of the best single effect (or the baseline): likelihood-ratio
    test, held-out LPD and the pair's adequacy. None with fewer than two testable effects."""
    best = None
    for i, a in enumerate(testable):
        for b in testable[i + 1:]:
            fam = ModelFamily(None, quantities, cal, pred, combine=(f"{a}+{b}", families[a], families[b], base))
            f = fam.fit(refine=False)
            if best is None or f.deviance < best[1].deviance:
                best = (fam, f, a, b)
    if best is None:
        return None
    fam, f, a, b = best
    ref_fam, ref_fit, ref_lpd = ref
    lr = ref_fit.deviance - f.deviance
    p = float(stats.chi2.sf(max(lr, 0.0), 1 if ref_fam is not base else 2))
    ho, _ = fam.held_out()
    lpd = float(ev.heldout_lpd(ho, fam.verdict_quantities()))
    return dict(pair=[a, b], values=[float(x) for x in fam.P[f.dense_index]], chi2=f.chi2, lr_stat=lr,
                p_value=p, against=ref_fam.name, needed=bool(p < alpha), heldout_rms_E=float(rms(ho["E"][0])),
                heldout_lpd=lpd, better=bool(p < alpha and lpd > ref_lpd),
                adequacy=ev.adequacy(fam, f, ho, rng), family=fam,
                note="the two effects combined from their single-effect simulations (multiplied, or by the "
                     "series law for a compliance); confirm with a simulation that has both switched on")


def next_measurement(candidates, families, rows, infos, Eq, tables, curve_sims=None):
    """Which measurement separates the candidates, with the simulator's predicted difference."""
    byname = {r["effect"]: r for r in rows}
    out = dict(candidates=list(candidates), measurements=[], predicted_differences=[])
    for c in candidates:
        out["measurements"].append(dict(effect=c, separating_measurement=infos[c].separating_measurement))
    # strength: predicted by every candidate at its fitted value (if the simulator gives it)
    a = candidates[0]
    for b in candidates[1:]:
        fa, fb = families[a], families[b]
        diff = {}
        for qname in ("E", "strength"):
            if qname in fa.MV and qname in fb.MV:
                ma, _ = fa.model_at(fa.fit(), qname) if qname in {q.name for q in fa.quantities} else (None, None)
                mb, _ = fb.model_at(fb.fit(), qname) if qname in {q.name for q in fb.quantities} else (None, None)
                if ma is not None and mb is not None:
                    # level-free: normalise both at the first composition
                    da = ma[0] - ma[0][0]
                    db = mb[0] - mb[0][0]
                    diff[qname] = [float(x) for x in np.exp(da - db) - 1.0]
        out["predicted_differences"].append(dict(pair=[a, b], values=[byname[a]["value"], byname[b]["value"]],
                                                 relative_difference_vs_cu=diff,
                                                 note="level-free ratio (normalised at the lowest Cu content) of "
                                                      "the two candidates' predictions at their fitted values"))
    seps = {infos[c].separating_measurement for c in candidates}
    out["summary"] = "; ".join(sorted(seps))
    return out


# ------------------------------------------------------------------------------ curves and bond forces
FEATURES = ("toe", "secant_ratio")
CURVE_ALPHA = 0.01


def _features(points):
    """(S, 2) curve features of the points (one per seed); rows of NaN where a curve is missing."""
    out = []
    for p in points:
        f = curve_features(*p.curve) if getattr(p, "curve", None) is not None else None
        out.append([np.nan, np.nan] if f is None else [f[k] for k in FEATURES])
    return np.array(out, dtype=float)


def _curve_chi2(meas, sim_mean, var):
    """chi2 of the measured features (one specimen per composition) against a model's seed-mean features."""
    ok = np.isfinite(meas) & np.isfinite(sim_mean)
    return float((((meas - sim_mean) ** 2) / var)[ok].sum()), int(ok.sum())


def curve_evidence(experiment, campaign, simulate, infos, diag, cal_rows, cache_dir=None):
    """Compare the measured curves' level-free shape with the simulated ones.

    Features per curve: start-up toe and secant/tangent ratio (curve_features). Their single-curve variance is
    pooled over the compositions from the baseline's seeds (S-1 dof each); chi2 = sum over curves and features
    of (measured - seed mean)^2 / (var (1 + 1/S)). The baseline mismatches when p < 0.01. For each effect that
    calibration absorbs in the moduli, every grid value is simulated with the same seeds; it "explains" the
    curves when its best value lowers the chi2 below the baseline's and below every other absorbed effect's by
    more than chi2_1(0.99) (likelihood ratio). Returns (json-ready dict, plot items); evidence, never a verdict
    from moduli.
    """
    kw = {} if cache_dir is None else {"cache_dir": cache_dir}
    seeds = list(campaign.seeds)
    rows = [i for i, c in enumerate(experiment.compositions) if c.curve is not None]
    if not rows:
        return None, []
    comps = [experiment.compositions[i] for i in rows]
    meas = []
    for c in comps:
        f = curve_features(c.curve.deflection, c.curve.force)
        meas.append([np.nan if f is None else f[k] for k in FEATURES])
    meas = np.array(meas, dtype=float)

    def model_features(effect, value):
        pts = [[simulate(SimRequest(c.cu_vol_frac, c.porosity, effect, value, s), campaign, want_curve=True, **kw)
                for s in seeds] for c in comps]
        return np.array([_features(p) for p in pts]), pts      # (n_curves, S, 2)

    fb, base_pts = model_features(None, None)
    if not np.isfinite(fb).any():
        return None, []
    dev = fb - np.nanmean(fb, axis=1, keepdims=True)
    dof = np.sum(np.isfinite(dev), axis=(0, 1)) - np.sum(np.isfinite(fb).any(axis=1), axis=0)
    var = np.nansum(dev ** 2, axis=(0, 1)) / np.maximum(dof, 1)
    var = np.maximum(var, np.array([1e-4, 1e-5])) * (1 + 1 / len(seeds))
    chi_b, n_b = _curve_chi2(meas, np.nanmean(fb, axis=1), var)
    p_b = float(stats.chi2.sf(chi_b, max(n_b, 1)))
    mismatch = p_b < CURVE_ALPHA
    table = []
    for k, c in enumerate(comps):
        zt = (meas[k, 0] - np.nanmean(fb[k, :, 0])) / np.sqrt(var[0])
        zs = (meas[k, 1] - np.nanmean(fb[k, :, 1])) / np.sqrt(var[1])
        table.append(dict(cu_vol_frac=c.cu_vol_frac, toe_measured=meas[k, 0], toe_simulated=np.nanmean(fb[k, :, 0]),
                          secant_measured=meas[k, 1], secant_simulated=np.nanmean(fb[k, :, 1]),
                          z_toe=zt, z_secant=zs,
                          differs=[name for name, z in (("start-up toe", zt), ("non-linearity before the peak", zs))
                                   if abs(z) > 3]))
    evidence = []
    for a in diag.absorbed + diag.weak:
        name = a["effect"]
        best = None
        for v in sorted(infos[name].grid):
            if float(v) == float(infos[name].baseline_value):
                continue
            try:
                fe, _ = model_features(name, float(v))
            except (RuntimeError, ValueError):        # a value the simulator cannot complete (collect_tables)
                continue
            chi, n = _curve_chi2(meas, np.nanmean(fe, axis=1), var)
            if best is None or chi < best[1]:
                best = (float(v), chi, n)
        if best is None:
            continue
        v, chi, n = best
        p = float(stats.chi2.sf(chi, max(n, 1)))
        evidence.append(dict(effect=name, value=v, chi2=chi, p_value=p, explains=False, a=a))
    # an absorbed effect is supported by the curves when it lowers their chi2 significantly below the baseline's
    # (likelihood ratio, 1 dof) and beats every other absorbed effect by the same margin
    lr_crit = float(stats.chi2.isf(CURVE_ALPHA, 1))
    for e in evidence:
        others = [o["chi2"] for o in evidence if o is not e]
        e["explains"] = bool(mismatch and chi_b - e["chi2"] > lr_crit
                             and all(o - e["chi2"] > lr_crit for o in others))
        e["consistent"] = bool(e["p_value"] >= CURVE_ALPHA)
    for e in evidence:
        a, name, v, chi, p = e.pop("a"), e["effect"], e["value"], e["chi2"], e["p_value"]
        if e["explains"]:
            a["curve_evidence"] = (f"The curves support it: with {name} = {v:.3g} the curve-shape chi2 falls from "
                                   f"{chi_b:.1f} (baseline) to {chi:.1f} on {n_b}"
                                   + ("" if e["consistent"] else " (still not fully consistent: p = "
                                      f"{p:.2g}; the grid is coarse)") + ".")
        elif mismatch:
            a["curve_evidence"] = "The curves do not single it out."
        else:
            a["curve_evidence"] = "The curves show no sign of it (their shape is the baseline's)."
    explaining = [e["effect"] for e in evidence if e["explains"]]
    where = sorted({d for r in table for d in r["differs"]})
    if not mismatch:
        summary = (f"The measured curves have the simulated shape (toe and secant/tangent ratio: chi2 = {chi_b:.1f} "
                   f"on {n_b}, p = {p_b:.2g}): the curves show no effect beyond a level.")
    else:
        summary = (f"The measured curves differ from the baseline's (chi2 = {chi_b:.1f} on {n_b}, p = {p_b:.2g}"
                   + (f"; {', '.join(where)}" if where else "") + "). "
                   + (f"Of the effects that calibration absorbs in the moduli, {', '.join(explaining)} "
                      "reproduce(s) the measured shape." if explaining else
                      "No absorbed effect of the library reproduces their shape."))
    plot = []
    for k, c in enumerate(comps):
        sims = [("baseline", base_pts[k][0].curve, "tab:red")]
        if diag.effect is not None and diag.value is not None:
            p = simulate(SimRequest(c.cu_vol_frac, c.porosity, diag.effect, diag.value, seeds[0]), campaign,
                         want_curve=True, **kw)
            if p.curve is not None:
                sims.append((diag.effect, p.curve, "tab:green"))
        for e, color in zip([e for e in evidence if e["explains"]], ["tab:purple", "tab:brown", "tab:olive"]):
            p = simulate(SimRequest(c.cu_vol_frac, c.porosity, e["effect"], e["value"], seeds[0]), campaign,
                         want_curve=True, **kw)
            sims.append((f"{e['effect']} {e['value']:.3g}", p.curve, color))
        plot.append(dict(cu_vol_frac=c.cu_vol_frac, measured=(c.curve.deflection, c.curve.force), simulated=sims))
    return dict(table=table, chi2_baseline=chi_b, n=n_b, p_value_baseline=p_b, mismatch=bool(mismatch),
                feature_std=[float(x) for x in np.sqrt(var)], evidence=evidence, explaining=explaining,
                summary=summary), plot


ROW_SPECIMENS = 5    # specimens suggested per recommended row
STRENGTH_GIVEN = " (the strengths are already in EXP.csv and in the verdict)"


def rows_for(spec, experiment, cal_rows):
    """The EXP.csv rows (dicts of cu_vol_frac, porosity, span_mm, b_mm, h_mm, rate_mm_s) of one separating row
    spec (effects.SEPARATING_ROWS): at the calibration composition, or at every row in the default test."""
    base = [experiment.compositions[i] for i in cal_rows] if spec["at"] == "calibration" else [
        c for c in experiment.compositions if c.setup.is_default]
    out = []
    for c in base:
        d = Setup()
        setup = Setup(span=d.span * spec.get("span_factor", 1.0), b=d.b * spec.get("b_factor", 1.0),
                      h=d.h * spec.get("h_factor", 1.0), rate=d.rate * spec.get("rate_factor", 1.0))
        por = float(spec.get("porosity", c.porosity))
        if abs(por - c.porosity) < 1e-9 and setup.is_default:
            continue
        out.append(dict(cu_vol_frac=float(c.cu_vol_frac), porosity=por, **setup.columns(), n=ROW_SPECIMENS,
                        _setup=setup))
    return out


def recommend_rows(experiment, campaign, simulate, diag, infos, cal_rows, cache_dir=None):
    """The separating measurement as EXP.csv rows, chosen by the simulator: every candidate's separating rows
    (effects.SEPARATING_ROWS) are simulated for every candidate at its fitted value (seed means, level calibrated
    as in the diagnosis), and the set of rows whose level-free predicted difference between two candidates is
    largest against the band (seed scatter + the experiment's pooled specimen scatter at ROW_SPECIMENS specimens)
    is recommended. Sets diag.next_measurement["rows"] (EXP.csv form), ["rows_csv"], ["separation"]."""
    nm = diag.next_measurement
    if nm is None:
        return None
    kw = {} if cache_dir is None else {"cache_dir": cache_dir}
    seeds = list(campaign.seeds)
    values = {r["effect"]: r["value"] for r in diag.ranking}
    cands = [c for c in nm["candidates"] if values.get(c) is not None]
    comps = experiment.compositions
    cv2 = float(np.mean([(c.E_std / c.E) ** 2 for c in comps if c.E_std > 0]))
    cal_c = [comps[i] for i in cal_rows]
    rival = diag.outside_rival or {}
    if rival and not rival.get("separated", True):      # the mechanism-free trend is a candidate too
        cands.append(TREND_RIVAL)
    if nm.get("versus_baseline"):                        # a leaning effect against no effect at all
        cands.append(BASELINE)
    cu_cal = float(np.mean([c.cu_vol_frac for c in cal_c]))

    def ln_mean(c_cu, por, meas, effect):
        if effect == TREND_RIVAL:                        # the baseline tilted by k (Cu - Cu_cal)
            m, v = ln_mean(c_cu, por, meas, None)
            return m + rival["slope_per_unit_cu"] * (c_cu - cu_cal), v
        if effect == BASELINE:
            effect = None
        value = None if effect is None else values[effect]
        E = [simulate(SimRequest(c_cu, por, effect, value, s, meas or ()), campaign, **kw).E for s in seeds]
        return float(np.log(np.mean(E))), float(np.var(E, ddof=1) / np.mean(E) ** 2 / len(seeds))

    options, seen = [], []
    for owner in nm["candidates"]:
        specs = tuple(getattr(infos.get(owner), "separating_rows", ()))
        if not specs or specs in seen:
            continue
        seen.append(specs)
        rows = [r for spec in specs for r in rows_for(spec, experiment, cal_rows)]
        if not rows:
            continue
        spec = list(specs)
        pred, var = {}, {}
        for e in cands:
            cal = np.mean([ln_mean(c.cu_vol_frac, c.porosity, c.setup.measurement(), e)[0] for c in cal_c])
            got = [ln_mean(r["cu_vol_frac"], r["porosity"], r["_setup"].measurement(), e) for r in rows]
            pred[e] = np.array([g[0] for g in got]) - cal
            var[e] = np.array([g[1] for g in got])
        best = None
        for i, a in enumerate(cands):
            for b in cands[i + 1:]:
                z = np.abs(pred[a] - pred[b]) / np.sqrt(var[a] + var[b] + cv2 / ROW_SPECIMENS)
                k = int(np.argmax(z))
                if best is None or z[k] > best[0]:
                    best = (float(z[k]), a, b, k, float(pred[a][k] - pred[b][k]))
        if best is not None:
            options.append(dict(effect=owner, spec=spec, rows=rows, separation=best[0],
                                pair=[best[1], best[2]], at_row=best[3], predicted_difference=best[4],
                                predicted={e: [float(x) for x in pred[e]] for e in cands}))
    if not options:
        nm["rows"] = []
        nm["rows_note"] = ("no separating measurement of these candidates can be written as rows: "
                           + nm.get("summary", ""))
        return nm
    top = max(options, key=lambda o: o["separation"])
    nm["rows"] = [{k: v for k, v in r.items() if not k.startswith("_")} for r in top["rows"]]
    nm["rows_csv"] = rows_csv(nm["rows"])
    nm["row_options"] = [{k: (v if k != "rows" else [{kk: vv for kk, vv in r.items() if not kk.startswith("_")}
                                                     for r in v]) for k, v in o.items()} for o in options]
    ratio = float(np.expm1(top["predicted_difference"]))      # the difference is in ln E: E_a / E_b - 1
    lead = (f"add these rows to EXP.csv (measure them, ROW_SPECIMENS specimens each): the simulator predicts "
            f"{top['pair'][0]} and {top['pair'][1]} to differ by {100 * ratio:+.1f} % in the level-free modulus "
            f"there, {top['separation']:.1f} x the expected band")
    others = sorted({infos[c].separating_measurement for c in nm["candidates"] if c in infos})
    nm["summary"] = (lead.replace("ROW_SPECIMENS", str(ROW_SPECIMENS))
                     + ("; other measurements that separate them: " + "; ".join(others) if others else "")
                     + (STRENGTH_GIVEN if nm.get("strength_given") else ""))
    return nm


def rows_csv(rows):
    """Rows in EXP.csv form (header + lines; E_GPa, E_std_GPa to be measured)."""
    cols = ("cu_vol_frac", "porosity", "span_mm", "b_mm", "h_mm", "rate_mm_s", "n")
    return "\n".join([",".join(cols)] + [",".join(f"{r[c]:.6g}" for c in cols) for r in rows]) + "\n"


SECOND_MEASUREMENTS = (("second span (support span x 0.7)", {"span_factor": 0.7}),
                       ("second loading rate (10x slower)", {"rate_factor": 0.1}))


def supports(simulate, feature):
    """Whether a simulator does `feature` beyond E of Table 1's test: it says so in its `supports` attribute,
    a set of "curve" (want_curve=True), "bonds" (want_bonds=True: per-bond forces), "measurement"
    (measurement=: another test, within simulate.check_measurement's range); a simulator without one does none."""
    return feature in getattr(simulate, "supports", ())


def candidate_predictions(experiment, campaign, simulate, diag, cache_dir=None):
    """The separating measurement, predicted by the simulator: each candidate at its fitted value at a second
    span and a second loading rate (SimPoint measurement=...), as the level-free ratio E(second)/E(first) per
    composition (seed mean) -- what the researcher would see -- and the candidates' difference in it."""
    if diag.next_measurement is None:
        return None
    kw = {} if cache_dir is None else {"cache_dir": cache_dir}
    seeds = list(campaign.seeds)
    values = {r["effect"]: r["value"] for r in diag.ranking}
    comps = experiment.compositions
    sims = {}
    names = list(diag.next_measurement["candidates"])
    if diag.next_measurement.get("versus_baseline"):
        names.append(BASELINE)
    for name in names:
        v = values.get(name)
        if (v is None and name != BASELINE) or not supports(simulate, "measurement"):
            continue
        for label, meas in SECOND_MEASUREMENTS:
            ratios = []
            try:
                for c in comps:
                    here = SimRequest(c.cu_vol_frac, c.porosity, None if name == BASELINE else name, v)
                    r = [simulate(dataclasses.replace(here, seed=s, measurement=meas), campaign, **kw).E /
                         simulate(dataclasses.replace(here, seed=s), campaign, **kw).E for s in seeds]
                    ratios.append(float(np.mean(r)))
            except ValueError:                 # a second test outside what the simulator can run
                continue
            sims.setdefault(label, {})[name] = ratios
    lines, best = [], None
    for label, per in sims.items():
        names = list(per)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                diff = np.array(per[a]) / np.array(per[b]) - 1.0
                k = int(np.argmax(np.abs(diff)))
                lines.append(f"{label}: E(second)/E(first) {a} " + ", ".join(f"{x:.3f}" for x in per[a])
                             + f"; {b} " + ", ".join(f"{x:.3f}" for x in per[b]) + " (Cu "
                             + ", ".join(f"{100 * c.cu_vol_frac:.1f}" for c in comps)
                             + f" %): largest difference {100 * diff[k]:+.1f} % at {100 * comps[k].cu_vol_frac:.1f} %")
                if best is None or abs(diff[k]) > abs(best[3]):
                    best = (label, a, b, float(diff[k]), comps[k].cu_vol_frac)
    diag.next_measurement["simulated"] = sims
    diag.next_measurement["predicted"] = lines
    if best is not None:
        diag.next_measurement["best"] = dict(measurement=best[0], pair=[best[1], best[2]],
                                             predicted_difference=best[3], at_cu_vol_frac=best[4])
        diag.next_measurement["summary"] = (f"{best[0]} separates {best[1]} and {best[2]} best: the simulator "
                                            f"predicts a {100 * best[3]:+.1f} % difference in the modulus ratio at "
                                            f"{100 * best[4]:.1f} vol.% Cu; also: "
                                            + diag.next_measurement["summary"])
    return sims
