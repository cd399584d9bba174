"""Writing the diagnosis: DIR/diagnosis.json (all numbers), DIR/report.md (for a researcher) and its PNGs."""
from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path

import numpy as np

from . import evidence as ev


def _clean(x):
    """JSON-ready: numpy scalars/arrays to Python, NaN/inf to None."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    if isinstance(x, Path):
        return str(x)
    return x


def diagnosis_dict(diag, experiment=None, campaign=None, timing=None):
    d = _clean(asdict(diag))
    if experiment is not None:
        d["experiment"] = str(experiment.path)
    if campaign is not None:
        d["campaign"] = _clean(campaign.as_json())
    if timing is not None:
        d["timing"] = _clean(timing)
    return d


def write_json(path, d):
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


# ------------------------------------------------------------------------------------------------ plots
def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_moduli(d, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    base = d["per_composition"]["baseline"]
    cu = np.array([r["cu_vol_frac"] for r in base]) * 100
    Eexp = np.array([r["E_exp"] for r in base]) / 1e9
    sem = np.array(d["_exp_sem"]) / 1e9 if "_exp_sem" in d else None
    std = np.array(d["_exp_std"]) / 1e9 if "_exp_std" in d else None
    ax.errorbar(cu, Eexp, yerr=std, fmt="o", color="tab:blue", capsize=4, label="experiment (± specimen std)",
                zorder=5)
    if sem is not None:
        ax.errorbar(cu, Eexp, yerr=sem, fmt="none", color="navy", capsize=0, lw=3, zorder=6)
    models = [("baseline", "tab:red", "baseline model")]
    named = d.get("named_model")
    if named and named in d["per_composition"]:
        what = f"{named} ({d['parameter']} = {d['value']:.3g})" if d.get("effect") else named
        models.append((named, "tab:green", f"with {what}"))
    for key, color, label in models:
        rows = d["per_composition"][key]
        Es = np.array([r["E_sim"] for r in rows]) / 1e9
        sd = np.array([r["E_sim_std"] for r in rows]) / 1e9
        ax.plot(cu, Es, "-", color=color, label=label + " (band: 2 sigma, seeds + calibration)")
        ax.fill_between(cu, Es - 2 * sd, Es + 2 * sd, color=color, alpha=0.2)
    for c in d["calibration"]["calibrate_at"]:
        ax.axvline(c * 100, color="grey", ls=":", lw=1)
    ax.annotate("calibration", xy=(d["calibration"]["calibrate_at"][0] * 100, ax.get_ylim()[0]),
                xytext=(3, 5), textcoords="offset points", color="grey", fontsize=8)
    ax.set_xlabel("copper content [vol.%]")
    ax.set_ylabel("flexural modulus E [GPa]")
    ax.set_title(f"E vs Cu content: verdict {d['verdict']}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_z(d, path):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    base = d["per_composition"]["baseline"]
    cu = np.array([r["cu_vol_frac"] for r in base]) * 100
    keys = ["baseline"] + ([d["named_model"]] if d.get("named_model") in d["per_composition"] else [])
    width = 0.35
    for k, (key, color) in enumerate(zip(keys, ["tab:red", "tab:green"])):
        z = [r["z"] for r in d["per_composition"][key]]
        ax.bar(np.arange(len(cu)) + (k - (len(keys) - 1) / 2) * width, z, width, color=color, label=key)
    for v in (-2, 2):
        ax.axhline(v, color="grey", ls="--", lw=1)
    ax.axhline(0, color="black", lw=0.8)
    ax.set_xticks(np.arange(len(cu)))
    ax.set_xticklabels([f"{c:.1f}" + (" (cal)" if r.get("role") == "calibration" else "")
                        for c, r in zip(cu, base)])
    ax.set_xlabel("copper content [vol.%]")
    ax.set_ylabel("z = ln(E_exp/E_sim) / sigma")
    ax.set_title("residual per composition (dashed: ±2 sigma)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_ranking(d, path):
    plt = _plt()
    rows = d["ranking"]
    fig, ax = plt.subplots(figsize=(6.4, 0.45 * len(rows) + 1.6))
    names = [r["effect"] for r in rows]
    after = [100 * r["heldout_rms_E_after"] for r in rows]
    before = 100 * d["gap_before"]["E"]["rms"]
    colors = ["tab:green" if r["significantly_better"] else ("lightgrey" if not r["identifiable"] else "tab:orange")
              for r in rows]
    y = np.arange(len(rows))[::-1]
    ax.barh(y, after, color=colors)
    ax.axvline(before, color="tab:red", ls="--", label=f"baseline {before:.1f} %")
    ax.set_yticks(y)
    ax.set_yticklabels([n + ("" if r["identifiable"] else " (absorbed)") for n, r in zip(names, rows)])
    ax.set_xlabel("held-out RMS relative error of E, each composition left out of the fit [%]")
    ax.set_title("effects ranked (green: significantly better; grey: not identifiable from moduli)", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_curves(curves, path):
    plt = _plt()
    items = curves.get("plot", [])
    if not items:
        return False
    fig, axes = plt.subplots(1, len(items), figsize=(3.2 * len(items), 3.4), squeeze=False)
    for ax, it in zip(axes[0], items):
        d, f = np.asarray(it["measured"][0]), np.asarray(it["measured"][1])
        ax.plot(d / max(d.max(), 1e-30), f / max(f.max(), 1e-30), "o", ms=2.5, color="tab:blue", label="measured")
        for label, (ds, fs), color in it["simulated"]:
            ds, fs = np.asarray(ds), np.asarray(fs)
            k = int(np.argmax(fs))
            ax.plot(ds[:k + 1] / max(ds[:k + 1].max(), 1e-30), fs[:k + 1] / max(fs.max(), 1e-30), "-",
                    color=color, label=label)
        ax.set_title(f"{100 * it['cu_vol_frac']:.1f} vol.% Cu", fontsize=9)
        ax.set_xlabel("deflection / at peak")
        ax.set_ylabel("force / peak")
        ax.legend(fontsize=7)
    fig.suptitle("curve shape (level-free): toe, slope, non-linearity before the peak", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


def roller_x(x, info):
    """x of the four rollers: supports centred on the beam at +-L/2, load points a inside them."""
    xc = 0.5 * (np.min(x) + np.max(x))
    L = info.get("span")
    a = info.get("load_offset")
    if not L or not a:
        L = 0.84 * (np.max(x) - np.min(x))
        a = L / 4
    return [xc - L / 2, xc - L / 2 + a, xc + L / 2 - a, xc + L / 2]


def force_share_field(bf, edges_x, edges_z):
    """Share of the total |F_n| carried by the bonds of each (x, z) cell: level-free, any bond set."""
    H, _, _ = np.histogram2d(np.asarray(bf["x"]), np.asarray(bf["z"]), bins=[edges_x, edges_z],
                             weights=np.abs(np.asarray(bf["F_n"])))
    return H / max(H.sum(), 1e-300)


def _edges(bf_base, bf_alt, nx=24, nz=8):
    x = np.concatenate([np.asarray(bf_base["x"]), np.asarray(bf_alt["x"])])
    z = np.concatenate([np.asarray(bf_base["z"]), np.asarray(bf_alt["z"])])
    return np.linspace(x.min(), x.max() + 1e-12, nx + 1), np.linspace(z.min(), z.max() + 1e-12, nz + 1)


def bond_map_summary(bf_base, bf_alt, info):
    """Where the load path changes: the share of the total |F_n| per (x, z) cell of the alternative minus the
    baseline's, summed over the compression (upper) vs tension (lower) half and within half a beam height of a
    roller vs the span. Works for different bond sets (pores remove bonds, coordination adds some)."""
    ex, ez = _edges(bf_base, bf_alt)
    d = force_share_field(bf_alt, ex, ez) - force_share_field(bf_base, ex, ez)
    xc, zc = 0.5 * (ex[1:] + ex[:-1]), 0.5 * (ez[1:] + ez[:-1])
    h = info.get("h", ez[-1] - ez[0])
    rollers = roller_x(np.asarray(bf_base["x"]), info)
    near = (np.min(np.abs(xc[:, None] - np.asarray(rollers)[None, :]), axis=1) < 0.5 * h)[:, None] & np.ones_like(
        zc, dtype=bool)[None, :]
    upper = np.zeros_like(near) | (zc > 0.5 * (ez[0] + ez[-1]))[None, :]
    a = np.abs(d)
    tot = max(a.sum(), 1e-300)
    return dict(share_compression_side=float(a[upper].sum() / tot), share_tension_side=float(a[~upper].sum() / tot),
                share_near_rollers=float(a[near].sum() / tot), share_span=float(a[~near].sum() / tot),
                fraction_of_cells_near_rollers=float(near.mean()),
                load_shift_to_compression_side=float(d[upper].sum()), load_shift_to_rollers=float(d[near].sum()),
                total_change=float(a.sum() / 2),
                bonds_baseline=int(len(bf_base["F_n"])), bonds_alternative=int(len(bf_alt["F_n"])),
                note="cells of the beam's x-z section; per cell the share of the total |F_n| (alternative minus "
                     "baseline, same packing); near rollers = cell centre within half a beam height of a roller")


def plot_bond_map(bf_base, bf_alt, alt_name, path, info=None):
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 6.8), sharex=True)
    for ax, bf, title in [(axes[0], bf_base, "baseline"), (axes[1], bf_alt, alt_name)]:
        F = np.asarray(bf["F_n"])
        lim = np.percentile(np.abs(F), 98) or 1.0
        sc = ax.scatter(np.asarray(bf["x"]) * 1e3, np.asarray(bf["z"]) * 1e3, c=F, s=4, cmap="coolwarm",
                        vmin=-lim, vmax=lim)
        ax.set_title(f"normal bond force F_n [N], {title} (red: tension, blue: compression)", fontsize=9)
        fig.colorbar(sc, ax=ax)
    ex, ez = _edges(bf_base, bf_alt)
    d = force_share_field(bf_alt, ex, ez) - force_share_field(bf_base, ex, ez)
    lim = np.abs(d).max() or 1.0
    m = axes[2].pcolormesh(ex * 1e3, ez * 1e3, 100 * d.T, cmap="PiYG", vmin=-100 * lim, vmax=100 * lim)
    fig.colorbar(m, ax=axes[2], label="% of total |F_n|")
    axes[2].set_title(f"which bonds carry the difference: share of |F_n|, {alt_name} - baseline", fontsize=9)
    for xr in roller_x(np.asarray(bf_base["x"]), info or {}):
        for ax in axes:
            ax.axvline(xr * 1e3, color="grey", lw=0.8, ls=":")
    for ax in axes:
        ax.set_ylabel("z [mm]")
    axes[2].set_xlabel("x [mm] (dotted: rollers)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ---------------------------------------------------------------------------------------------- markdown
def _pct(x):
    return "–" if x is None else f"{100 * x:.1f} %"


def _fmt(x, spec=".3g"):
    return "–" if x is None else format(x, spec)


def _adequacy_text(a):
    if not a:
        return ""
    return (f"held-out chi2 {a['heldout_chi2']:.1f} on {a['n_points']} points, p = {a['p_value']:.2g} against "
            f"{a['replicates']} replicated experiments ({'consistent' if a['adequate'] else 'inconsistent'} with "
            f"the band at {a['alpha']:g})")


def _weights_text(d):
    w = (d.get("weights") or {}).get("weights")
    if not w:
        return ""
    top = sorted(w.items(), key=lambda kv: -kv[1])[:3]
    return "Model weights (marginal likelihood): " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in top) + "."


ONE_PREDICTED_ROW = ("; but with one predicted row no effect can be judged on a held-out row (each would be "
                     "fitted to the row it predicts), so the cause may still be in the library: measure two "
                     "or more compositions besides the calibration one. ")
TREND_TEXT = "an effect outside the library that only changes how E rises with Cu"


def _trend_text(d):
    """What a mechanism-free trend in Cu does to the gap (the user's hint at the missing effect's shape)."""
    out = d.get("outside_rival") or {}
    if out.get("slope_per_unit_cu") is None:
        return ""
    k = out["slope_per_unit_cu"]
    return (f"A trend without a mechanism, ln E tilted by {_fmt(k)} per unit Cu fraction (E rising "
            f"{'faster' if k > 0 else 'slower'} with Cu than simulated), leaves a held-out RMS error of "
            f"{_pct(out['heldout_rms_E'])}. ")


def verdict_sentence(d):
    v = d["verdict"]
    gb, ga = d["gap_before"]["E"], d["gap_after"]["E"]
    ex = d.get("explained") or {}
    ad = _adequacy_text(d.get("adequacy"))
    weights = _weights_text(d)
    if v == "none":
        lean = d.get("leaning")
        hint = ""
        if lean:
            hint = (f"The data lean towards {lean['effect']} ({lean['parameter']} = {_fmt(lean['value'])}"
                    + (" at its grid end" if lean.get("at_grid_end") else "")
                    + f": weight {100 * lean['weight']:.0f} % against the baseline's "
                    f"{100 * lean['baseline_weight']:.0f} %, held-out RMS error {_pct(lean['heldout_rms_E_before'])} "
                    f"→ {_pct(lean['rms_E_after'])} with it fitted, "
                    f"{_pct(lean['heldout_rms_E_after'])} leaving each composition out), but "
                    + ("it is weakly identifiable from these moduli and never tested for the verdict (its "
                       f"likelihood-ratio p = {lean['p_value']:.2g})" if lean.get("weak") else
                       f"its likelihood-ratio p = {lean['p_value']:.2g} does not reach the {lean['p_needed']:.2g} "
                       "that a gap needs when several effects are tested")
                    + ": a hint, not a finding; an effect outside the library with a similar shape would read the "
                      "same."
                    + (f" What would settle it: {d['next_measurement']['summary']}." if d.get("next_measurement")
                       else "") + " ")
        return ("**Verdict: none.** The calibrated baseline predicts the other compositions within the scatter "
                f"of the seeds and specimens (held-out RMS error {_pct(gb['rms'])} ± {_pct(gb['std'])}, "
                f"chi2 p = {d['tests']['gap']['p_value']:.2g}): there is no significant gap in the moduli. "
                + hint + weights)
    if v == "unexplained":
        return ("**Verdict: unexplained.** The calibrated baseline misses the held-out compositions significantly "
                f"(held-out RMS error {_pct(gb['rms'])}, gap test p = {d['tests']['gap']['p_value']:.2g}; "
                f"residual shape: {ex.get('residual_shape', d['shape']['label'])}), and no effect of the library, "
                "alone or in pairs, closes a significant part of it on held-out compositions"
                + (": the cause is outside the library. " if len(gb["per_composition"]) > 1 else ONE_PREDICTED_ROW)
                + _trend_text(d) + weights)
    out = d.get("outside_rival") or {}
    if v == "partial" and out.get("trend_better"):
        return (f"**Verdict: partial — {d['effect']}** ({d['parameter']} = {_fmt(d['value'])}) closes "
                f"{100 * ex.get('fraction_removed', 0):.0f} % of the held-out gap ({_pct(gb['rms'])} → "
                f"{_pct(ga['rms'])}) and its residual is consistent with the band ({ad}), but a trend outside the "
                f"library, ln E tilted by {_fmt(out['slope_per_unit_cu'])} per unit Cu fraction with no mechanism, "
                f"describes the data better (Bayes factor {_fmt(1 / out['bayes_factor'])} for the trend, bootstrap "
                f"p = {out['p_value_trend_better']:.2g} under {d['effect']}; held-out RMS error "
                f"{_pct(out['heldout_rms_E'])}): {d['effect']} is at most part of the answer, and an effect the "
                "library does not contain is at work. " + weights)
    if v == "partial":
        return (f"**Verdict: partial — {d['effect']}** ({d['parameter']} = {_fmt(d['value'])}) closes "
                f"{100 * ex.get('fraction_removed', 0):.0f} % of the held-out gap ({_pct(gb['rms'])} → "
                f"{_pct(ga['rms'])}), but the residual it leaves is inconsistent with the band ({ad}; residual "
                f"shape: {ex.get('residual_shape')}): something the library does not contain is at work too. "
                + weights)
    if v == "ambiguous":
        out = d.get("outside_rival") or {}
        alone = len(d["candidates"]) == 1
        between = " and ".join(d["candidates"]) if alone else ", ".join(d["candidates"])
        if out and not out.get("separated", True):
            between += f" and {TREND_TEXT}"
            trend = (f" A trend outside the library (ln E tilted by {_fmt(out['slope_per_unit_cu'])} per unit Cu "
                     f"fraction, no mechanism) fits as well (Bayes factor {_fmt(out['bayes_factor'])} for "
                     f"{d['effect']}, bootstrap p = {out['p_value']:.2g}): the data do not confirm the "
                     f"mechanism of {d['effect']}.")
        else:
            trend = ""
        what = ("closes the held-out gap significantly" if alone else
                "Each closes the held-out gap significantly")
        return (f"**Verdict: ambiguous** between {between}. "
                + (f"{d['effect']} {what}" if alone else what)
                + f" ({'' if alone else 'best: ' + d['effect'] + ', '}{_pct(gb['rms'])} → {_pct(ga['rms'])}) and "
                f"is consistent with the band ({ad}{'' if alone else ' for ' + d['effect']}), but "
                + ("" if alone else "the moduli cannot tell the candidates apart: ")
                + f"the candidates are consistent with the data, not confirmed by it.{trend} Next measurement: "
                f"{d['next_measurement']['summary']}. " + weights)
    if v == "two_effects":
        t = d.get("two_effects") or {}
        return (f"**Verdict: two effects — {' + '.join(d['effects'])}** (at "
                f"{', '.join(_fmt(x) for x in t.get('values', []))}). No single effect is consistent with the "
                f"band; together they are ({ad}), and the held-out gap shrinks {_pct(gb['rms'])} → "
                f"{_pct(ga['rms'])}. {t.get('note', '')}. " + weights)
    return (f"**Verdict: {v}** ({d['parameter']} = {_fmt(d['value'])}). The baseline's held-out RMS error in E "
            f"{_pct(gb['rms'])} ± {_pct(gb['std'])} shrinks to {_pct(ga['rms'])} ± {_pct(ga['std'])} with this "
            f"effect; it is significantly better than the baseline and than every other effect, and its residual "
            f"is consistent with the band ({ad}). " + weights)


def write_markdown(d, out_dir, figures):
    L = [f"# Gap diagnosis: {Path(d.get('experiment', 'EXP.csv')).name}", "", verdict_sentence(d), "",
         f"What the verdict means: {d.get('meaning', '')}.", ""]
    L += _honesty_section(d)
    g = d["tests"]["gap"]
    L += ["## Where the gap lies", "",
          f"Calibration: {', '.join(d['calibration']['calibrate'])} at "
          f"{', '.join(f'{100 * c:.1f}' for c in d['calibration']['calibrate_at'])} vol.% Cu (level factor "
          f"{d['calibration']['E_level_factor']:.4g} on the simulated E). Gap test on the predicted compositions: "
          f"chi2 = {g['chi2']:.2f} on {g['dof']} dof, p = {g['p_value']:.3g}; the gap is "
          f"{'significant' if g['significant'] else 'not significant'} at {g['alpha']} "
          f"({g.get('rule', 'omnibus chi2')}"
          f"{': found by an effect of the library' if g.get('by_effect_lr') else ''}).", "",
          f"Shape of ln(E_exp/E_sim) against Cu: **{d['shape']['label']}** "
          f"(slope {d['shape']['slope_per_unit_cu'] / 100:+.3f} per vol.%; lowest AIC at degree "
          f"{d['shape']['best_aic_degree']}).", ""]
    if "moduli" in figures:
        L += [f"![E vs Cu]({figures['moduli']})", ""]
    keys = ["baseline"] + ([d["named_model"]] if d.get("named_model") in d["per_composition"] else [])
    head = "| Cu [vol.%] | role | E_exp [GPa] | " + " | ".join(
        f"E_sim {k} [GPa] | residual {k} | z {k}" for k in keys) + " |"
    L += [head, "|" + "---|" * (3 + 3 * len(keys))]
    for i, r in enumerate(d["per_composition"]["baseline"]):
        cells = [f"{100 * r['cu_vol_frac']:.1f}", r.get("role", ""), f"{r['E_exp'] / 1e9:.3f}"]
        for k in keys:
            rk = d["per_composition"][k][i]
            cells += [f"{rk['E_sim'] / 1e9:.3f} ± {rk['E_sim_std'] / 1e9:.3f}", f"{100 * rk['residual']:+.1f} %",
                      f"{rk['z']:+.2f}"]
        L.append("| " + " | ".join(cells) + " |")
    L += ["", "residual = E_exp/E_sim − 1; z = ln(E_exp/E_sim) over the band (specimen standard error + seed "
              "scatter of the simulated mean + calibration uncertainty).", ""]
    if "z" in figures:
        L += [f"![z per composition]({figures['z']})", ""]
    if d.get("curves"):
        c = d["curves"]
        L += ["### Curves", "", c.get("summary", ""), ""]
        if c.get("table"):
            L += ["| Cu [vol.%] | toe measured | toe simulated | z | secant/tangent measured | simulated | z |",
                  "|---|---|---|---|---|---|---|"]
            for r in c["table"]:
                L.append(f"| {100 * r['cu_vol_frac']:.1f} | {r['toe_measured']:.3f} | {r['toe_simulated']:.3f} | "
                         f"{r['z_toe']:+.1f} | {r['secant_measured']:.3f} | {r['secant_simulated']:.3f} | "
                         f"{r['z_secant']:+.1f} |")
            L.append("")
        if "curves" in figures:
            L += [f"![curves]({figures['curves']})", ""]
    if d.get("bond_map"):
        b = d["bond_map"]
        L += ["### Which bonds carry the difference", "",
              f"Baseline vs {b['alternative']} ({_fmt(b['value'])}) at {100 * b['cu_vol_frac']:.1f} vol.% Cu "
              f"(seed {b['seed']}; {b['bonds_baseline']} vs {b['bonds_alternative']} bonds): "
              f"{_pct(b['total_change'])} of the total bond load moves. Of the change, "
              f"{_pct(b['share_compression_side'])} is on the compression side and "
              f"{_pct(b['share_tension_side'])} on the tension side; {_pct(b['share_near_rollers'])} within half a "
              f"beam height of a roller ({_pct(b['fraction_of_cells_near_rollers'])} of the section), "
              f"{_pct(b['share_span'])} in the span. Net load shift to the compression side "
              f"{100 * b['load_shift_to_compression_side']:+.1f} %, towards the rollers "
              f"{100 * b['load_shift_to_rollers']:+.1f} % of the total.", ""]
        if "bonds" in figures:
            L += [f"![bond forces]({figures['bonds']})", ""]
    L += ["## Which unmodelled effect", "",
          "Each effect is refitted (its one parameter; E_b recalibrated at the calibration composition only) and "
          "scored by leave-one-composition-out over the predicted compositions. p: likelihood-ratio test "
          f"against the baseline (chi2, 1 dof; Bonferroni level {d['tests']['effect_alpha']:.3g}).", "",
          "Before → after: the held-out compositions' RMS error of E without the effect → with it at its fitted "
          "value (the gap left once it is added); in brackets, each composition predicted with the parameter "
          "fitted without it (the figure the ranking uses).", "",
          "| rank | effect | parameter | fitted | held-out RMS E before → after (leave one out) | p vs baseline | "
          "identifiable |"
          " significantly better |", "|---|---|---|---|---|---|---|---|"]
    for r in d["ranking"]:
        extra = ""
        if r.get("heldout_rms_strength_after") is not None:
            extra = f" (strength {_pct(r['heldout_rms_strength_before'])} → {_pct(r['heldout_rms_strength_after'])})"
        phys = (f" (at the calibrated level: {_fmt(r['value_physical'])})"
                if r.get("level_exponent") and r.get("value_physical") is not None else "")
        L.append(f"| {r['rank']} | {r['effect']} | {r['parameter']} [{r['unit']}] | {_fmt(r['value'])}{phys}"
                 f"{' (grid end)' if r.get('at_grid_end') else ''} | "
                 f"{_pct(r['heldout_rms_E_before'])} → {_pct(r['rms_E_after'])} "
                 f"({_pct(r['heldout_rms_E_after'])}){extra} | "
                 f"{r['p_value']:.2g} | {'yes' if r['identifiable'] else 'no'} | "
                 f"{'**yes**' if r['significantly_better'] else 'no'} |")
        if r.get("weak"):
            L[-1] = L[-1].replace("| yes |", "| weak |", 1)
    L.append("")
    if "ranking" in figures:
        L += [f"![ranking]({figures['ranking']})", ""]
    if d["tests"]["separation"]:
        L += ["Best vs each other significant effect (parametric bootstrap under 'the rival is true', and the ratio "
              "of the marginal likelihoods):", ""]
        for s in d["tests"]["separation"]:
            L.append(f"- {s['best']} vs {s['rival']}: delta chi2 = {s['delta_chi2']:.2f}, p = {s['p_value']:.3f}, "
                     f"Bayes factor {s['bayes_factor']:.3g} "
                     f"({'separated' if s['separated'] else 'not separated'}: needs p < "
                     f"{d['tests']['separation_alpha']} and a Bayes factor >= {d['tests']['bayes_factor_separate']:g})")
        L.append("")
    if d["absorbed"]:
        L += ["### Absorbed by calibration (not identifiable from moduli alone)", ""]
        for a in d["absorbed"]:
            L.append(f"- **{a['effect']}**: {a['reason']}. What would show it: {a['separating_measurement']}."
                     + (f" {a['curve_evidence']}" if a.get("curve_evidence") else ""))
        L.append("")
    if d.get("weak"):
        L += ["### Weakly identifiable from these moduli", ""]
        for a in d["weak"]:
            L.append(f"- **{a['effect']}**: {a['reason']}. What would show it: {a['separating_measurement']}."
                     + (f" {a['curve_evidence']}" if a.get("curve_evidence") else ""))
        L.append("")
    if d.get("next_measurement"):
        n = d["next_measurement"]
        title = ("The measurement that would show the leaning effect" if n.get("versus_baseline") else
                 "The measurement that separates the candidates")
        L += [f"### {title}", "", n["summary"] + ".", ""]
        for pd in n["predicted_differences"]:
            for q, vals in pd["relative_difference_vs_cu"].items():
                L.append(f"- {pd['pair'][0]} vs {pd['pair'][1]}, {q}: level-free difference per composition "
                         + ", ".join(f"{100 * v:+.1f} %" for v in vals))
        for line in n.get("predicted", []):
            L.append(f"- {line}")
        L.append("")
        if n.get("rows"):
            L += ["The recommended measurement as EXP.csv rows (measure E_GPa, E_std_GPa and add them to the file):",
                  "", "```", n["rows_csv"].rstrip(), "```", ""]
        elif n.get("rows_note"):
            L += [n["rows_note"] + ".", ""]
    if d.get("two_effects"):
        t = d["two_effects"]
        if "pair" in t:
            why = ("a trend outside the library describes the data better than the best single effect"
                   if t.get("fitted_because") == "trend_better" else "no single effect is consistent with the band")
            if not ev.pair_fits(t):
                outcome = "the pair does not explain it"
            elif t.get("outside_separated", True):
                outcome = "two effects explain it"
            else:
                vt = t.get("versus_trend") or {}
                outcome = (f"the pair fits, but the data do not separate it from the trend outside the library "
                           f"(bootstrap p = {vt.get('p_value', float('nan')):.2g}, Bayes factor "
                           f"{vt.get('bayes_factor', float('nan')):.2g}; a named model needs p < "
                           f"{vt.get('alpha', float('nan')):g} and >= {vt.get('bayes_factor_needed', float('nan')):g}): "
                           f"not named")
            L += ["### Two effects together?", "",
                  f"{why[0].upper() + why[1:]}, so every pair of testable effects was fitted. "
                  f"Best pair: {' + '.join(t['pair'])} at {', '.join(_fmt(v) for v in t['values'])}: "
                  f"likelihood-ratio p = {t['p_value']:.2g} against {t['against']}, held-out RMS "
                  f"{_pct(t['heldout_rms_E'])}; adequacy: {_adequacy_text(t['adequacy'])} → **{outcome}**. "
                  f"{t['note']}.", ""]
    gb, ga = d["gap_before"], d["gap_after"]
    L += ["## How far it shrinks", "",
          f"Held-out RMS relative error of E: before {_pct(gb['E']['rms'])} (68 % over repeats of the experiment: "
          f"{_pct(gb['E']['ci68'][0])}–{_pct(gb['E']['ci68'][1])}), after {_pct(ga['E']['rms'])} ("
          + (f"the gap at the effect's true magnitude, 68 %: {_pct(ga['E']['true_gap_ci68'][0])}–"
             f"{_pct(ga['E']['true_gap_ci68'][1])}; " if ga["E"].get("true_gap_ci68") else "")
          + f"over repeats of the experiment: {_pct(ga['E']['ci68'][0])}–{_pct(ga['E']['ci68'][1])})"
          + (f"; leaving each composition out of the fit, {_pct(ga['E']['rms_leave_one_out'])}"
             if ga["E"].get("rms_leave_one_out") is not None else "") + "."
          + (f" Strength: {_pct(gb['strength']['rms'])} → {_pct(ga['strength']['rms'])}." if "strength" in gb
             and "strength" in ga else ""), ""] + _candidates_after(d) + [
          "Before: " + gb["method"] + ".", ""] + (["After: " + ga["method"] + ".", ""]
                                                  if ga.get("method") != gb.get("method") else [])
    if d.get("notes"):
        L += ["## Notes", ""] + [f"- {n}" for n in d["notes"]] + [""]
    (Path(out_dir) / "report.md").write_text("\n".join(L))


def _candidates_after(d):
    """For an ambiguous verdict between library effects, the gap each candidate would leave, with its own interval
    at its true magnitude (replicates drawn from that candidate): the figures above are the first candidate's."""
    if d["verdict"] != "ambiguous":
        return []
    L = [f"Each candidate's own figures (each taken as the truth, with replicates of its own; the figures above "
         f"are those of {d['effect']}, the first by held-out prediction; the weights are the models' marginal "
         f"likelihoods):", ""]
    weights = (d.get("weights") or {}).get("weights") or {}
    for r in d["ranking"]:
        if r["effect"] in d["candidates"] and r.get("true_gap_ci68"):
            lo, hi = r["true_gap_ci68"]
            w = f", weight {100 * weights[r['effect']]:.0f} %" if r["effect"] in weights else ""
            L.append(f"- {r['effect']} ({r['parameter']} = {_fmt(r['value'])}{w}): after {_pct(r['rms_E_after'])} "
                     f"(the gap at its true magnitude, 68 %: {_pct(lo)}–{_pct(hi)}); leaving each composition out, "
                     f"{_pct(r['heldout_rms_E_after'])}")
    return L + [""] if len(L) > 3 else []       # two candidates of the library at least


def _honesty_section(d):
    """How sure the tool is: the named model's adequacy, how much of the gap it removes, the residual left, the
    model weights."""
    L = ["## How sure the tool is", ""]
    a, ex = d.get("adequacy"), d.get("explained") or {}
    named = d.get("named_model") or "baseline"
    if a:
        L.append(f"- Adequacy of {named}: {_adequacy_text(a)}; in-sample chi2 at the fit {a['chi2_at_fit']:.1f} "
                 f"on {a['dof_at_fit']} dof, p = {a['p_value_at_fit']:.2g}.")
    if ex:
        L.append(f"- Held-out RMS error of E {_pct(ex['heldout_rms_before'])} → {_pct(ex['heldout_rms_after'])}: "
                 f"{100 * ex['fraction_removed']:.0f} % of the gap removed; held-out chi2 "
                 f"{ex['heldout_chi2_before']:.1f} → {ex['heldout_chi2_after']:.1f}; the residual left: "
                 f"{ex['residual_shape']} (slope {ex['residual_slope_per_unit_cu'] / 100:+.3f} per vol.%).")
    w = d.get("weights")
    if w:
        L += ["", "| model | weight | ln marginal likelihood |", "|---|---|---|"]
        for k, v in sorted(w["weights"].items(), key=lambda kv: -kv[1]):
            L.append(f"| {k} | {100 * v:.1f} % | {w['log_marginal'][k]:.2f} |")
        L += ["", f"Prior: {w['prior']}."
              + (f" Absorbed by calibration, not weighed: {', '.join(w['absorbed_not_weighed'])}."
                 if w.get("absorbed_not_weighed") else ""), ""]
    b = d.get("band")
    if b:
        L += ["", "What limits the diagnosis — the band of E (relative sd): "
              + ", ".join(f"{100 * r['cu_vol_frac']:.1f} %: specimens {100 * r['specimen_sd']:.1f} %, seeds "
                          f"{100 * r['seed_sd']:.1f} %" for r in b["rows"])
              + f" ({b['seeds']} seeds). Mean band of a predicted row with more seeds (specimens x1 / x2): "
              + ", ".join(f"{S} seeds {100 * x1:.1f} / {100 * x2:.1f} %" for S, x1, x2 in _band_pairs(b)) + "."
              + ("" if not b.get("by_beam") else
                 f" With a beam larger in every dimension ({b['seeds']} seeds; an estimate: seed variance ∝ "
                 f"volume^-{b['seed_variance_volume_exponent']:g}, which on the default beam held to about 30 % in "
                 "the seeds' sd; time per solve about ∝ particles): "
                 + ", ".join(f"{o['beam_factor']:g}× ({o['particles_factor']:.1f}× the particles) "
                             f"{100 * o['band_sd_mean']:.1f} %" for o in b["by_beam"]) + ".")]
        sc = b.get("seed_correlation")
        if sc:
            used = sc.get("rho_in_covariance", 0.0)
            L.append(f"- The packing seeds' pooled correlation across rows in this campaign is {sc['rho']:+.2f} "
                     f"(resolution ±{sc['resolution']:.2f}): "
                     + ("consistent with independent seeds, so the band treats them as independent."
                        if not used else
                        f"not independent; the band takes {used:+.2f} of the seed variance as shared by every row "
                        f"(which the calibrated level absorbs), the seed part of the band x {1 - used:.2f}."))
        for sp in b["separation"]:
            at = sp["separable_at"]
            L.append(f"- {sp['pair'][0]} vs {sp['pair'][1]}: separating chi2 "
                     + ", ".join(f"{o['chi2']:.1f}" for o in sp["by_campaign"] if o["specimens_factor"] == 1)
                     + f" at {', '.join(str(S) for S in sorted({o['seeds'] for o in sp['by_campaign']}))} seeds; "
                     + (f"separable (chi2 > 3.84) from {at['seeds']} seeds and {at['specimens_factor']} x the "
                        "specimens" if at else "not separable by more seeds or twice the specimens")
                     + ("" if not sp.get("by_beam") else
                        "; on a larger beam: " + ", ".join(f"{o['beam_factor']:g}× {o['chi2']:.1f}"
                                                           for o in sp["by_beam"]))
                     + ("" if at or sp.get("separable_with_beam") else ": measure the recommended rows"))
    L.append("")
    return L


def _band_pairs(b):
    by = {(o["seeds"], o["specimens_factor"]): o["band_sd_mean"] for o in b["by_campaign"]}
    return [(S, by[(S, 1)], by[(S, 2)]) for S in sorted({o["seeds"] for o in b["by_campaign"]})]


def write_report(d, out_dir, curves=None, bonds=None):
    """diagnosis.json, report.md and the PNGs. d: diagnosis_dict(...) (+ private '_exp_*' keys, dropped)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = {}
    plot_moduli(d, out / "E_vs_cu.png")
    figures["moduli"] = "E_vs_cu.png"
    plot_z(d, out / "residual_z.png")
    figures["z"] = "residual_z.png"
    plot_ranking(d, out / "ranking.png")
    figures["ranking"] = "ranking.png"
    if curves and plot_curves(curves, out / "curves.png"):
        figures["curves"] = "curves.png"
    if bonds is not None:
        plot_bond_map(bonds["base"], bonds["alt"], bonds["alt_name"], out / "bond_forces.png", bonds.get("info"))
        figures["bonds"] = "bond_forces.png"
    public = {k: v for k, v in d.items() if not k.startswith("_")}
    public["figures"] = figures
    write_json(out / "diagnosis.json", public)
    write_markdown(public, out, figures)
    return public
