"""Pictures and VTK files of a four-point bending run (`bpm bend --dumps N`):
side view of the beam with the bonds coloured by their normal force
(compression blue, tension red) at three load levels (as the seed's Fig. 3),
legacy-VTK files of particles and bonds for ParaView, and E versus copper
content (Fig. 4)."""
from __future__ import annotations

import glob
import json
import re
from pathlib import Path

import numpy as np

from .io import read_bond_dump, read_particle_dump


def snapshots(run_dir):
    parts = {int(re.findall(r"(\d+)$", p)[0]): p
             for p in glob.glob(str(Path(run_dir) / "dump.particles.*"))}
    bonds = {int(re.findall(r"(\d+)$", p)[0]): p
             for p in glob.glob(str(Path(run_dir) / "dump.bonds.*"))}
    return [(s, parts[s], bonds[s]) for s in sorted(set(parts) & set(bonds))]


def write_vtk(path, p, b):
    """Legacy VTK polydata: particles as vertices (radius, id), bonds as lines
    (normal force, sigma, tau, broken)."""
    ids = p["id"].astype(int)
    index = {i: k for k, i in enumerate(ids)}
    pts = np.column_stack([p["x"], p["y"], p["z"]])
    keep = [k for k in range(len(b["atom1"]))
            if int(b["atom1"][k]) in index and int(b["atom2"][k]) in index]
    n, m = len(pts), len(keep)
    with open(path, "w") as f:
        f.write("# vtk DataFile Version 3.0\nliggghts-bpm particles and bonds\nASCII\n"
                "DATASET POLYDATA\n")
        f.write(f"POINTS {n} double\n")
        np.savetxt(f, pts, fmt="%.9g")
        f.write(f"VERTICES {n} {2 * n}\n")
        np.savetxt(f, np.column_stack([np.ones(n, int), np.arange(n)]), fmt="%d")
        f.write(f"LINES {m} {3 * m}\n")
        lines = np.array([[2, index[int(b["atom1"][k])], index[int(b["atom2"][k])]]
                          for k in keep], dtype=int).reshape(-1, 3)
        np.savetxt(f, lines, fmt="%d")
        f.write(f"POINT_DATA {n}\nSCALARS radius double 1\nLOOKUP_TABLE default\n")
        np.savetxt(f, p["radius"], fmt="%.9g")
        f.write("SCALARS id int 1\nLOOKUP_TABLE default\n")
        np.savetxt(f, ids, fmt="%d")
        f.write(f"CELL_DATA {n + m}\n")
        for name in ("Fn", "sigma", "tau", "broken"):
            f.write(f"SCALARS {name} double 1\nLOOKUP_TABLE default\n")
            np.savetxt(f, np.concatenate([np.zeros(n), b[name][keep]]), fmt="%.9g")


def load_level_steps(step, F, snap_steps, fraction=0.5, k_peak=None):
    """Steps of three Fig. 3-like panels among the dumped snapshot steps: on
    the rising branch at `fraction` of the peak load, at the peak (the last
    snapshot not after it), and the last snapshot (after failure when the
    run went past the peak). step, F: the load curve; k_peak: index of the
    peak in it (default the largest F; a DEM run passes its quasi-static
    peak, bending.quasi_static_peak, not a spike at failure)."""
    step, F, snaps = np.asarray(step), np.asarray(F), np.asarray(sorted(snap_steps))
    if len(snaps) == 0:
        raise ValueError("no snapshots to choose load levels from")
    k_peak = int(np.argmax(F)) if k_peak is None else int(k_peak)
    rising = snaps[snaps <= step[k_peak]]
    if len(rising) == 0:
        rising = snaps[:1]
    at_peak = rising[-1]
    part = rising[np.argmin(np.abs(np.interp(rising, step, F) - fraction * F[k_peak]))] \
        if len(rising) > 1 else rising[0]
    return sorted({int(part), int(at_peak), int(snaps[-1])})


def not_intact_count(bonds_initial, bond_dump):
    """Bonds not intact at a snapshot: the bonds the beam started with minus
    the intact ones in the dump. Broken bonds, lost ones (partner atom gone)
    and bonds that left with their atoms together; a broken bond leaves the
    dump at the next reneighboring, so counting its broken flags undercounts."""
    return int(bonds_initial - np.count_nonzero(np.asarray(bond_dump["broken"]) == 0))


def bond_counts(curve, step, bonds_initial, bond_dump):
    """(broken, lost, not_intact) at a snapshot step: broken and lost from the
    curve row of that step (the bond style's counts, compute bond/musen [2]
    and [4]; None without a row or a lost column), not_intact_count (None
    without the initial count)."""
    broken = lost = None
    if curve is not None:
        k = np.nonzero(curve["step"] == step)[0]
        if len(k):
            broken = int(curve["broken"][k[0]])
            lost = int(curve["lost"][k[0]]) if curve.get("lost") is not None else None
    not_intact = not_intact_count(bonds_initial, bond_dump) if bonds_initial else None
    return broken, lost, not_intact


def count_title(broken, lost, not_intact):
    """Panel title's bond counts: broken and lost each from its own count;
    bonds gone without being counted as either (left with their atoms) named
    apart; without a curve row only the dump's bonds not intact."""
    if broken is None:
        return (f", bonds not intact {not_intact} (broken or lost: no curve row)" if not_intact is not None
                else ", broken bonds unknown (no curve row, no initial bond count)")
    text = f", broken bonds {broken} (cumulative)"
    if lost is not None:
        text += f", lost {lost}"
        gone = None if not_intact is None else not_intact - broken - lost
        if gone:
            text += f", {gone} more gone with their atoms"
    return text


def side_view(path, snaps, run_info=None, levels=3, steps=None):
    """Fig. 3-like panels: x-z projection, bonds coloured by F_n; `steps`
    picks the snapshots (default: `levels` evenly spaced). Panel titles
    give the load, the roller travel and the cumulative broken and lost
    bond counts, each from its own column of the curve (bond_counts); returns
    one dict per panel (step, F, droll, broken, lost, title)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.colors import TwoSlopeNorm
    if steps is not None:
        by_step = {s: (s, pp, bb) for s, pp, bb in snaps}
        missing = [s for s in steps if s not in by_step]
        if missing:
            raise ValueError(f"no dump at step(s) {missing}")
        chosen = [by_step[s] for s in steps]
    else:
        chosen = [snaps[int(round(k))] for k in np.linspace(1, len(snaps) - 1, levels)] \
            if len(snaps) > levels else snaps
    data = [(s, read_particle_dump(pp)[1], read_bond_dump(bb)[1]) for s, pp, bb in chosen]
    fmax = max(np.abs(b["Fn"]).max() if len(b["Fn"]) else 0 for _, _, b in data) or 1.0
    norm = TwoSlopeNorm(vmin=-fmax, vcenter=0.0, vmax=fmax)
    p0 = data[0][1]
    aspect = (np.ptp(p0["x"]) + 2 * p0["radius"].max()) / (np.ptp(p0["z"]) + 2 * p0["radius"].max())
    panel = 10.0 / aspect + 0.55
    fig, axes = plt.subplots(len(data), 1, figsize=(11.5, panel * len(data) + 0.5), dpi=130,
                             sharex=True, squeeze=False, constrained_layout=True)
    curve = None
    if run_info is not None:
        from .bending import read_curve_columns
        c = read_curve_columns(Path(run_info["dir"]) / "curve.txt")
        curve = dict(step=c["step"], F=c["F"], d=c["droll"], broken=c["broken"], lost=c.get("lost"))
    panels = []
    for ax, (step, p, b) in zip(axes[:, 0], data):
        ids = p["id"].astype(int)
        index = np.full(ids.max() + 1, -1)
        index[ids] = np.arange(len(ids))
        ok = (b["broken"] == 0)
        i1 = index[b["atom1"][ok].astype(int)]
        i2 = index[b["atom2"][ok].astype(int)]
        seg = np.stack([np.column_stack([p["x"][i1], p["z"][i1]]),
                        np.column_stack([p["x"][i2], p["z"][i2]])], axis=1) * 1e3
        ax.scatter(p["x"] * 1e3, p["z"] * 1e3, s=(p["radius"] / p["radius"].max()) ** 2 * 2,
                   color="0.8", lw=0, zorder=1)
        order = np.argsort(np.abs(b["Fn"][ok]))
        lc = LineCollection(seg[order], cmap="coolwarm", norm=norm, linewidths=0.8, zorder=2)
        lc.set_array(b["Fn"][ok][order])
        ax.add_collection(lc)
        if run_info is not None and "vars" in run_info:
            v = run_info["vars"]
            zlim = (p["z"].min() - p["radius"].max(), p["z"].max() + p["radius"].max())
            for X, Z in ((v["xl1"], v["zl1"]), (v["xl2"], v["zl2"]),
                         (v["xu1"], v["zu1"]), (v["xu2"], v["zu2"])):
                ax.add_patch(plt.Circle((X * 1e3, Z * 1e3), v["rroller"] * 1e3, fill=False,
                                        color="0.35", lw=1.0, zorder=3))
            ax.set_ylim(zlim[0] * 1e3 - 0.15 * np.ptp(zlim) * 1e3, zlim[1] * 1e3 + 0.15 * np.ptp(zlim) * 1e3)
        title = f"step {step}"
        panel = dict(step=int(step), F=None, droll=None)
        k = None
        if curve is not None:
            k = int(np.argmin(np.abs(curve["step"] - step)))
            panel.update(F=float(curve["F"][k]), droll=float(curve["d"][k]))
            title += f": load {curve['F'][k] * 1e3:.2f} mN, roller {curve['d'][k] * 1e6:.2f} µm"
        initial = run_info.get("bonds") if run_info is not None else None
        panel["broken"], panel["lost"], panel["not_intact"] = bond_counts(curve, step, initial, b)
        title += count_title(panel["broken"], panel["lost"], panel["not_intact"])
        panel["title"] = title
        panels.append(panel)
        ax.set_title(title, fontsize=9, loc="left")
        ax.set_aspect("equal")
        ax.set_ylabel("z (mm)")
    axes[-1, 0].set_xlabel("x (mm)")
    cb = fig.colorbar(lc, ax=axes[:, 0].tolist(), fraction=0.02, pad=0.01, aspect=30)
    cb.set_label("bond normal force (N): compression < 0 < tension")
    fig.savefig(path)
    plt.close(fig)
    return panels


def modulus_vs_copper(path, sim, experiment=None, label="DEM (musen/elastic)"):
    """E versus copper content (seed's Fig. 4): sim = list of (vol%, E_Pa);
    experiment: optional list of (vol%, E_Pa, error_Pa)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4), dpi=130)
    s = np.array(sorted(sim))
    ax.plot(s[:, 0], s[:, 1] / 1e9, "o-", color="C0", label=label)
    if experiment is not None and len(experiment):
        e = np.array(sorted(experiment))
        ax.errorbar(e[:, 0], e[:, 1] / 1e9, yerr=(e[:, 2] / 1e9 if e.shape[1] > 2 else None),
                    fmt="s", color="k", capsize=3, label="experiment")
    ax.set_xlabel("copper content (vol%)")
    ax.set_ylabel("flexural modulus E (GPa)")
    ax.grid(alpha=0.3)
    ax.legend(frameon=False)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def make_pictures(run_dir, levels=3, at_load_levels=False):
    """VTK files of every dump snapshot and the Fig. 3-like side view of a
    run directory; returns dict(snapshots, vtk, side_view, panels).
    at_load_levels: panels at half the peak load, at the peak and at the end
    (load_level_steps) instead of `levels` evenly spaced snapshots."""
    run_dir = Path(run_dir)
    snaps = snapshots(run_dir)
    if not snaps:
        raise FileNotFoundError(f"{run_dir}: no dump.particles.* / dump.bonds.* files "
                                f"(run `bpm bend` with --dumps N)")
    vtk = []
    for s, pp, bb in snaps:
        path = run_dir / f"beam_{s:09d}.vtk"
        write_vtk(path, read_particle_dump(pp)[1], read_bond_dump(bb)[1])
        vtk.append(str(path))
    info = json.loads((run_dir / "run.json").read_text())
    info["dir"] = str(run_dir)
    side = run_dir / "side_view_bond_forces.png"
    steps = None
    if at_load_levels:
        from .bending import quasi_static_peak, read_curve_columns
        c = read_curve_columns(run_dir / "curve.txt")
        k_peak, _ = quasi_static_peak(c)
        steps = load_level_steps(c["step"], c["F"], [s for s, _, _ in snaps], k_peak=k_peak)
    panels = side_view(side, snaps, run_info=info, levels=levels, steps=steps)
    return dict(snapshots=len(snaps), vtk=vtk, side_view=str(side), panels=panels)
