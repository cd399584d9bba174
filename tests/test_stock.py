"""A fair stock comparison: the harmonic path gives
every bond its own rest length and the musen/elastic normal stiffness, and
a bending summary refuses to print a modulus when the curve has no linear
range or the run is not quasi-static."""
import json
import math

import numpy as np
import pytest

from conftest import ROOT
from liggghts_bpm import bending, generator, io, stock

SCALE = [0.2, 0.45, 0.45]
E_B, D_B = 6e9, 20e-6


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    prm = generator.load_params(ROOT / "inputs" / "sample_65.5.json")
    prm.setdefault("generator", {})["flat_faces"] = True
    g = generator.generate(prm, seed=3, scale=SCALE)
    d = tmp_path_factory.mktemp("stockbeam")
    generator.write_outputs(g, d / "beam.data", d / "beam.json")
    return d / "beam.data"


def kn_by_hand(x, r, bonds):
    """k_n = E_b A/L0 from the README's bond law: D = min(D_b, 2r_i, 2r_j),
    A = pi D^2/4, L0 = |d| - sqrt(r_i^2 - R_b^2) - sqrt(r_j^2 - R_b^2)."""
    out = []
    for i, j in bonds:
        D = min(D_B, 2 * r[i], 2 * r[j])
        Rb = D / 2
        L0 = np.linalg.norm(x[i] - x[j]) - math.sqrt(r[i] ** 2 - Rb ** 2) - math.sqrt(r[j] ** 2 - Rb ** 2)
        out.append(E_B * math.pi * D ** 2 / 4 / L0)
    return np.array(out)


def test_prepared_harmonic_deck_has_every_bond_at_its_rest_length(beam, tmp_path):
    """From the prepared run directory alone (beam.data + harmonic_coeffs.in,
    read back as LIGGGHTS reads them): each bond's centre distance within
    1e-4 of its type's r0, and 2K within 1e-3 of that bond's musen/elastic
    k_n; the run states the maximum pre-strain."""
    o = bending.BendingOptions(data=str(beam), out=str(tmp_path / "run"), model="harmonic",
                               prepare_only=True, no_static=True, quiet=True)
    info = bending.bend(o)
    d = io.read_data(tmp_path / "run" / "beam.data")
    coeffs = stock.read_harmonic_coeffs(tmp_path / "run" / "harmonic_coeffs.in")
    btypes = np.array([int(w.split()[1]) for w in bond_lines(tmp_path / "run" / "beam.data")])
    assert len(btypes) == len(d["bonds"]) > 100
    assert set(btypes) == set(coeffs)                     # every type used has its coefficients
    x, r = d["positions"], d["radii"]
    dist = np.linalg.norm(x[d["bonds"][:, 0]] - x[d["bonds"][:, 1]], axis=1)
    r0 = np.array([coeffs[t][1] for t in btypes])
    K = np.array([coeffs[t][0] for t in btypes])
    pre = np.abs(dist - r0) / r0
    assert pre.max() <= 1e-4 * (1 + 1e-9)
    assert np.abs(2 * K / kn_by_hand(x, r, d["bonds"]) - 1).max() <= 1e-3 * (1 + 1e-9)
    assert info["harmonic"]["max_prestrain"] == pytest.approx(pre.max(), rel=1e-9)
    assert info["harmonic"]["ntypes"] == len(coeffs) < len(d["bonds"])
    assert info["relax_steps"] > 0 and info["vars"]["relax"] == "damped"


def bond_lines(path):
    lines = path.read_text().splitlines()
    k = lines.index("Bonds")
    out = []
    for line in lines[k + 1:]:
        if not line.strip():
            if out:
                break
            continue
        out.append(line)
    return out


def test_coarse_length_classes_prestrain_the_bonds(beam):
    """The old 64-class binning (class-mean r0) starts bonds far from rest:
    its reported pre-strain, checked by hand, is above 1e-4 (so the bound
    of the default is not automatic)."""
    d = io.read_data(beam)
    ht = stock.harmonic_bond_types(d, E_B, D_B, ntypes=8)
    r0 = {k + 1: c[1] for k, c in enumerate(ht["coeffs"])}
    x, b = d["positions"], d["bonds"]
    pre = [abs(np.linalg.norm(x[i] - x[j]) - r0[t]) / r0[t] for (i, j), t in zip(b, ht["types"])]
    assert max(pre) == pytest.approx(ht["max_prestrain"], rel=1e-9)
    assert ht["max_prestrain"] > 1e-3


def test_greedy_classes_bound_and_minimal():
    """Each value within tol of its class centre; values spaced by more than
    2 tol each get a class, values inside one 2 tol window share one."""
    tol = 1e-4
    v = 1e-5 * (1 + 2.5 * tol) ** np.arange(50)
    cls, c = stock.greedy_classes(v, tol)
    assert len(c) == 50
    w = 1e-5 * (1 + np.linspace(0, 1.9 * tol, 30))
    cls, c = stock.greedy_classes(np.random.default_rng(1).permutation(w), tol)
    assert len(c) == 1
    u = np.random.default_rng(2).uniform(1e-5, 2e-5, 500)
    cls, c = stock.greedy_classes(u, tol)
    assert (np.abs(u - c[cls]) / c[cls]).max() <= tol * (1 + 1e-12)


def fake_run(tmp_path, F, d, Fsup=None, kin=None):
    """A run directory with run.json (rows, rollers, section) and a curve:
    supports fixed, load rows down by d, total load F."""
    run = tmp_path / "run"
    run.mkdir()
    L, a, b, h = 1.08e-3, 0.27e-3, 1.15e-4, 1.06e-4
    xr = dict(sup1=0.0, sup2=L, load1=a, load2=L - a)
    info = dict(x_rows=xr, vars=dict(xl1=0.0, xl2=L, xu1=a, xu2=L - a, vload=0.01),
                b=b, h=h, section_x=[a, L / 2, L - a], bonds=100, particles=50,
                model="harmonic", harmonic=dict(ntypes=10, max_prestrain=5e-5,
                                                max_stiffness_dev=1e-4))
    (run / "run.json").write_text(json.dumps(info))
    col = {c: i for i, c in enumerate(bending.COLS)}
    rows = np.zeros((len(d), len(bending.COLS)))
    rows[:, col["step"]] = np.arange(len(d))
    rows[:, col["droll"]] = d
    rows[:, col["F"]] = F
    rows[:, col["Fsup"]] = F if Fsup is None else Fsup
    rows[:, col["kin"]] = 0 if kin is None else kin
    rows[:, col["zu"]] = -d
    rows[:, col["zm"]] = -1.1 * d
    rows[:, col["zs1"]] = rows[:, col["zs3"]] = -d
    rows[:, col["zs2"]] = -1.05 * d
    np.savetxt(run / "curve.txt", rows)
    return run, (L, a, b, h)


def summary(res):
    import contextlib
    import io as _io
    buf = _io.StringIO()
    with contextlib.redirect_stdout(buf):
        bending.report(res)
    return buf.getvalue()


def test_summary_refuses_a_modulus_without_linear_range(tmp_path):
    """A start transient far above the later response (as the pre-strained
    harmonic runs had): no point of the rise lies in 15-60 % of the peak
    before the peak, so no linear range; the summary says so loudly and
    prints no 'E (eq. 6 ...) =' line."""
    d = np.linspace(0, 1e-6, 80)
    F = 2e3 * d
    F[1:4] = [14e-3, 9e-3, 3e-3]                 # 14 mN spike against 2 mN at the end
    run, _ = fake_run(tmp_path, F, d)
    res = bending.analyse_dir(run)
    assert res["linear_range_found"] is False and res["E_determined"] is False
    text = summary(res)
    assert "E: NOT DETERMINED (no linear range" in text
    assert "NO LINEAR RANGE FOUND" in text
    assert "E (eq. 6" not in text and "E (constant-moment zone" not in text
    assert "never break" in text                 # stock harmonic bonds: no strength to give


def test_summary_refuses_a_modulus_of_a_dynamic_run(tmp_path):
    """A linear rise but lower and upper roller loads that disagree (a beam
    still ringing): not quasi-static, no modulus printed."""
    d = np.linspace(0, 1e-6, 80)
    F = 2e3 * d
    run, _ = fake_run(tmp_path, F, d, Fsup=0.5 * F)
    res = bending.analyse_dir(run)
    assert res["linear_range_found"] is True and res["quasi_static"] is False
    text = summary(res)
    assert "E: NOT DETERMINED (run not quasi-static" in text and "E (eq. 6" not in text


def test_summary_prints_the_modulus_of_a_quasi_static_linear_run(tmp_path):
    """The same beam, linear and balanced: E by eq. (6) by hand,
    E = F a^2 (3L - 4a)/(b h^3 delta) (two loads F/2 at a from the supports)."""
    k = 2e3
    d = np.linspace(0, 1e-6, 80)
    run, (L, a, b, h) = fake_run(tmp_path, k * d, d)
    res = bending.analyse_dir(run)
    assert res["E_determined"] is True
    assert res["E_beam"] == pytest.approx(k * a ** 2 * (3 * L - 4 * a) / (b * h ** 3), rel=1e-6)
    assert f"E (eq. 6, beam deflection at the load rows) = {res['E_beam'] / 1e9:.3f} GPa" in summary(res)


def test_maxwell_count_and_floppy_modes_of_a_central_force_network():
    """A simple-cubic cube of 3x3x3 nodes with nearest-neighbour central
    bonds (Z < 6): its floppy modes by the rigidity matrix are at least
    Maxwell's 3N - 6 - N_b; adding every face diagonal makes the frame
    rigid in the rank count (floppy 0 less the redundant ones)."""
    idx = np.array([(i, j, k) for i in range(3) for j in range(3) for k in range(3)], float)
    n = len(idx)
    pairs = np.array([(p, q) for p in range(n) for q in range(p + 1, n)
                      if np.isclose(np.linalg.norm(idx[p] - idx[q]), 1)])
    m = stock.maxwell_count(n, len(pairs))
    f = stock.central_force_floppy_modes(idx, pairs)
    assert m["floppy_lower_bound"] == 3 * n - 6 - len(pairs) > 0
    assert f["floppy"] >= m["floppy_lower_bound"]
    assert f["floppy"] - f["self_stress"] == m["floppy_lower_bound"]   # rank-nullity
    # all edges and face diagonals of each unit cube: triangulated, rigid
    diag = np.array([(p, q) for p in range(n) for q in range(p + 1, n)
                     if np.isclose(np.linalg.norm(idx[p] - idx[q]), math.sqrt(2))])
    f2 = stock.central_force_floppy_modes(idx, np.vstack([pairs, diag]))
    assert f2["floppy"] == 0
    assert stock.maxwell_count(n, len(pairs), constraints_per_bond=6, dof_per_node=6)["Z_isostatic"] == 2


@pytest.mark.parametrize("pair", ["gran", "none"])
def test_granular_contacts_act_on_bonded_pairs_despite_special_bonds(exe, tmp_path, pair):
    """Why --model harmonic runs without contacts by default: LIGGGHTS 3.8's
    granular neighbour lists ignore special_bonds, so a bonded, overlapping
    pair (as most generator bonds are) repels under pair gran even with
    special_bonds lj/coul 0 0 0. Two copper spheres (r 10 um) 18 um apart
    with a harmonic bond at its rest length and negligible K: with pair gran
    the pair is a neighbour and separates (Hertz push of ~0.57 N), with
    pair none it stays at rest to round-off."""
    from conftest import deck_head, run_deck
    x = np.array([[0.0, 0.0, 0.0], [18e-6, 0.0, 0.0]])
    io.write_data(tmp_path / "two.data", io.DataFile(x, 2e-5, 8930.0, [(0, 1)], box=((-1e-4, 1e-4),) * 3))
    contacts = ("hard_particles  yes\npair_style      gran model hertz tangential history\n"
                "pair_coeff      * *\nspecial_bonds   lj/coul 0.0 0.0 0.0\n"
                "fix m1 all property/global youngsModulus peratomtype 1.2e11\n"
                "fix m2 all property/global poissonsRatio peratomtype 0.34\n"
                "fix m3 all property/global coefficientRestitution peratomtypepair 1 0.5\n"
                "fix m4 all property/global coefficientFriction peratomtypepair 1 0.3\n"
                if pair == "gran" else "pair_style      none\n")
    deck = (deck_head("two.data", skin=5e-6) + "bond_style      harmonic\nbond_coeff      1 1e-6 1.8e-05\n"
            + contacts + "fix             integ all nve/sphere\ntimestep        1e-10\n"
            "variable        dx equal x[2]-x[1]\nthermo_style    custom step v_dx\n"
            "thermo_modify   format float %.15g\nrun             50\n")
    r = run_deck(tmp_path, deck, executable=exe)
    dx = r.thermo()["dx"]
    log = (tmp_path / "log.liggghts").read_text()
    if pair == "gran":
        assert "Total # of neighbors = 1" in log           # the bonded pair is a contact pair
        assert dx[-1] - dx[0] > 1e-8                      # and it pushes apart
    else:
        assert abs(dx[-1] - dx[0]) < 1e-15
