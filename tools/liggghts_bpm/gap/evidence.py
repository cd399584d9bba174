"""How well a model predicts, whether it is adequate, how sure the tool is, and the verdict that follows.

Pure functions on model families (inference.ModelFamily: `fit`, `held_out`, `predict`, `model_at`,
`chi2_all`, `deviance_with_extra_variance`, `P`, `MV`, `verdict_quantities`) and on plain dicts; nothing
here reads files or runs the simulator.

* Held-out log predictive density (LPD), leave one composition out:
      LPD = sum_h -1/2 (z_h^2 + ln(2 pi sigma_h^2)),   z_h = (y_h - yhat_{-h}) / sigma_h
  An effect that widens its own band lowers z but pays ln sigma^2, so a wider band is not rewarded (the
  held-out chi2 alone would reward it).
* Adequacy of a named model: its held-out chi2 T = sum_h z_h^2 against the distribution of T in experiments
  replicated from that model at its fitted value (within the specimen and seed band, level recalibrated and
  the parameter refitted in every replicate): p = (1 + #{T* >= T}) / (B + 1). The replicates carry the
  correlation that the shared calibration level gives the held-out residuals, which a chi2 table ignores.
* Weights: marginal likelihood over each model's parameter, uniform prior on its grid range [p_lo, p_hi]:
      ML = 1/(p_hi - p_lo) int exp(-D(p)/2) dp      (D the deviance, -2 ln p(y_pred | y_cal) + const)
  the baseline ML = exp(-D_0/2), and "none of these": the baseline plus an independent departure
  delta_h ~ N(0, tau^2) at every predicted composition, tau log-uniform on TAU_RANGE. Equal prior probability
  for every model; weights = ML / sum ML.
"""
from __future__ import annotations

import numpy as np
from scipy import stats
from scipy.special import logsumexp

ALPHA_ADEQUACY = 0.01        # a named model's held-out residual must be consistent with its band at this level
N_ADEQUACY = 1000            # replicated experiments of the adequacy test
TAU_RANGE = (0.01, 0.5)      # "none of these": an unknown departure of 1-50 % in ln Q at each composition
N_TAU = 41
LOG_2PI = float(np.log(2 * np.pi))


def heldout_lpd(ho, quantities):
    """Held-out log predictive density summed over the verdict quantities (ho: ModelFamily.held_out()[0])."""
    total = 0.0
    for q in quantities:
        _, z, var = ho[q.name]
        total = total + np.sum(-0.5 * (z ** 2 + np.log(var) + LOG_2PI), axis=-1)
    return total


def heldout_chi2(ho, quantities):
    return sum(np.sum(ho[q.name][1] ** 2, axis=-1) for q in quantities)


def replicate(fam, fit, n, rng, quantities=None):
    """Experiments drawn from `fam` at `fit` within the band (the calibrated prediction plus the specimens' and
    seeds' scatter): {quantity: (n, C)} of ln Q, for `quantities` that fam models (default: its verdict
    quantities)."""
    ys = {}
    for q in fam.verdict_quantities() if quantities is None else quantities:
        if q.name not in fam.MV:
            continue
        pr = fam.predict(fit, q)
        sd = np.sqrt(q.s2 + fam.model_at(fit, q.name)[1][0])
        ys[q.name] = np.log(pr["E_sim"]) + rng.standard_normal((n, len(sd))) * sd
    return ys


def adequacy(fam, fit, ho, rng, n_boot=N_ADEQUACY, alpha=ALPHA_ADEQUACY):
    """Is the model's held-out residual consistent with its band? Parametric bootstrap of the held-out chi2."""
    quantities = fam.verdict_quantities()
    t_obs = float(heldout_chi2(ho, quantities))
    ho_b, _ = fam.held_out(replicate(fam, fit, n_boot, rng))
    t_boot = heldout_chi2(ho_b, quantities)
    p = float((1 + np.sum(t_boot >= t_obs)) / (n_boot + 1))
    n_points = sum(ho[q.name][1].shape[-1] for q in quantities)
    chi2_fit = float(fit.chi2)
    n_par = 0 if fit.value is None else int(np.size(fit.value))
    dof_fit = max(n_points - n_par, 1)
    return dict(heldout_chi2=t_obs, n_points=int(n_points), p_value=p, alpha=alpha, adequate=bool(p >= alpha),
                replicates=int(n_boot), chi2_at_fit=chi2_fit, dof_at_fit=int(dof_fit),
                p_value_at_fit=float(stats.chi2.sf(chi2_fit, dof_fit)),
                method="held-out chi2 (leave one composition out) against experiments replicated from the "
                       "model at its fitted value within the specimen and seed band, each recalibrated and "
                       "refitted; also the in-sample chi2 at the fit against chi2(points - parameters)")


def log_marginal(fam, base_value=None):
    """ln of the marginal likelihood of a family over its parameter(s) (uniform prior on each grid's range; a
    pair: the product of its two effects' ranges); a family without a parameter: -D/2. Relative to the same
    data-only constant for every family."""
    f = -0.5 * np.asarray(fam.chi2_all(), dtype=float)
    fmax = float(f.max())
    axes = fam.axes
    if any(len(a) < 2 for a in axes):
        return fmax
    g = np.exp(f - fmax).reshape([len(a) for a in axes])
    for a in reversed(axes):             # a pair: the product grid, integrated axis by axis
        g = np.trapz(g, a, axis=-1) / (a[-1] - a[0])
    return float(fmax + np.log(max(float(g), 1e-300)))


def log_marginal_none_of_these(base, tau_range=TAU_RANGE, n_tau=N_TAU):
    """"None of these": the baseline plus an independent departure N(0, tau^2) at each predicted
    composition, tau log-uniform on tau_range (quadrature over ln tau)."""
    taus = np.exp(np.linspace(np.log(tau_range[0]), np.log(tau_range[1]), n_tau))
    f = np.array([-0.5 * float(base.deviance_with_extra_variance(t ** 2)) for t in taus])
    fmax = float(f.max())
    lt = np.log(taus)
    integral = np.trapz(np.exp(f - fmax), lt) / (lt[-1] - lt[0])
    best_tau = float(taus[int(np.argmax(f))])
    return float(fmax + np.log(max(integral, 1e-300))), best_tau


def model_weights(base, families, names):
    """Posterior weights of the baseline, each named family and "none of these" (equal prior probabilities)."""
    logs = {"baseline": log_marginal(base)}
    for n in names:
        logs[n] = log_marginal(families[n])
    logs["none of these"], tau = log_marginal_none_of_these(base)
    keys = list(logs)
    lv = np.array([logs[k] for k in keys])
    w = np.exp(lv - logsumexp(lv))
    return dict(weights={k: float(x) for k, x in zip(keys, w)}, log_marginal={k: float(logs[k]) for k in keys},
                none_of_these_tau=tau,
                prior=(f"equal prior probability for the baseline, each effect that may be chosen and 'none of "
                       f"these'; within an effect a uniform prior on its parameter's grid range; 'none of "
                       f"these' = the baseline plus an independent departure N(0, tau^2) in ln Q at every "
                       f"predicted composition, tau log-uniform on [{tau_range_text()}]"))


def tau_range_text():
    return f"{TAU_RANGE[0]:g}, {TAU_RANGE[1]:g}"


def pair_fits(pair):
    """The best pair is significantly better than the best single effect (or the baseline) and adequate."""
    return pair is not None and bool(pair.get("better")) and pair["adequacy"]["adequate"]


def decide(gap_significant, better, candidates, adequacy_best, pair, outside_separated=True, outside_better=False):
    """The verdict from the tests (every argument plain data).

    gap_significant: the baseline misses the held-out compositions (inference's gap rule);
    better: names of effects significantly better than the baseline (LR test and held-out LPD), best first;
    candidates: the best and every rival the bootstrap cannot separate from it, each adequate;
    adequacy_best: adequacy() of the best effect, or None;
    pair: the best pair {"pair": [a, b], "better": bool (LR and LPD against the best single), "adequacy": ...,
          "outside_separated": bool (the data separate the pair from the trend in Cu, as a named single effect
          must be)} or None;
    outside_separated: the data separate the best effect from a mechanism-free trend in Cu (an effect outside
          the library); when not, even a lone adequate candidate is only consistent with the data: ambiguous;
    outside_better: the data separate that trend from the best effect in the trend's favour: the best effect is
          then only a partial account (partial), whatever its own adequacy.
    Returns (verdict, named effects).
      none         no significant gap;
      <effect>     one effect closes the gap, adequate, separated from every rival;
      ambiguous    several adequate effects close it and the moduli cannot separate them, or one does and
                   the data cannot separate it from an effect outside the library (a trend in Cu);
      two_effects  no single effect is adequate, or the best one is but the trend describes the data better; a
                   pair is significantly better (than that effect, or the baseline), adequate and separated from
                   the trend;
      partial      the best effect closes a significant part of the gap but leaves a residual inconsistent
                   with its band, or an effect outside the library (the trend) describes the data better
                   (the effect named, the residual reported);
      unexplained  the gap is significant and no effect of the library closes a significant part of it (a pair
                   that does but that the data cannot tell from the trend is not named).
    """
    if not gap_significant:
        return "none", []
    separated_pair = pair_fits(pair) and pair.get("outside_separated", True)
    if not better:
        if separated_pair:
            return "two_effects", list(pair["pair"])
        return "unexplained", []
    if adequacy_best["adequate"] and outside_better:
        if separated_pair:
            return "two_effects", list(pair["pair"])
        return "partial", [better[0]]
    if adequacy_best["adequate"]:
        alone = len(candidates) <= 1 and outside_separated
        return (better[0], [better[0]]) if alone else ("ambiguous", list(candidates))
    if separated_pair:
        return "two_effects", list(pair["pair"])
    return "partial", [better[0]]


VERDICT_MEANING = {
    "none": "no significant gap: the calibrated model predicts the other compositions within the band",
    "ambiguous": "several effects each close the gap and are consistent with the band, or one does but an effect "
                 "outside the library that only changes how E rises with Cu would fit as well; the data cannot "
                 "tell them apart (consistent with, not confirmed by, the data)",
    "two_effects": "no single effect is consistent with the band, or the one that is is described better by a "
                   "trend in Cu without a mechanism; two effects together are consistent with the band and "
                   "separated from that trend",
    "partial": "the named effect closes a significant part of the gap, but the residual it leaves is "
               "inconsistent with the band, or an effect outside the library describes the data better: "
               "something else is at work too",
    "unexplained": "the gap is significant and no effect of the library closes a significant part of it (a pair "
                   "that would, but that the data cannot tell from a trend in Cu without a mechanism, is not named)",
    "effect": "one effect closes the gap, its residual is consistent with the band, and it is separated from "
              "every other effect of the library and from a trend in Cu without a mechanism; the best explanation "
              "the library has, not a proof: an effect outside the library that changes these rows' moduli (and "
              "strengths) the same way within the band would read the same",
}
