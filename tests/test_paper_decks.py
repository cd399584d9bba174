"""Paper decks (examples/paper): generation -> bonding -> four-point bending
in one LIGGGHTS run, on 2 MPI ranks.

* the in-deck packing of a small beam reaches its copper fraction, every
  particle is bonded into one network (fix bond/create/musen connect yes);
* the in-deck packing is compacted between flat walls on the four long
  faces and relaxed against them as rigid walls: every particle inside
  them, the particles' extents the nominal section (as bpm generate
  --flat-faces);
* beams generated in the deck and by `bpm generate --flat-faces` (same PSD,
  fraction, coordination, three seeds each) have moduli (quasi-static
  linear solver with the DEM's Hertz rollers, liggghts_bpm.static; nominal
  section) that agree within their scatter;
* the loading stage runs end to end in the deck (rollers placed on the
  generated beam, curve file and run.json that `bpm analyse`
  reads), also with 'source python' on a generator file;
* bad input stops with a clear error.

The small beam is the walled-faces case, the Table 1 beam at scale 0.4
(1.708 x 0.1024 x 0.094 mm, about 1020 particles, span 1.44 mm; the
Python generator's periodic packing needs sides of at least
2 (d_max + 0.2 r_mean) = 85 um, i.e. scale >= 0.37). BPM_DRIVER=path runs
another build of the driver."""
import json
import math
import re
import subprocess

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from conftest import MPIRUN, ROOT

from liggghts_bpm.io import read_data
from liggghts_bpm import bending, generator, params, static
from liggghts_bpm.model import Beam, Loading, Rollers, SolveOptions

DECK = ROOT / "examples" / "paper" / "in.sample_65.5"
PHI = 0.655
TABLE1 = (4.27e-3, 2.56e-4, 2.35e-4)
BEAM = tuple(0.4 * v for v in TABLE1)               # L, b, h (m): Table 1 at scale 0.4
SCALE = [a / b for a, b in zip(BEAM, TABLE1)]       # bpm generate --scale SX SY SZ
SPAN = 3.6e-3 * BEAM[0] / TABLE1[0]                 # the deck's span for this length
EB, NUB, DB = 6e9, 0.3, 20e-6
# insertion seeds of in.generate_beam (primes > 10000): seedA seed1..seed4
SEEDS = {1: (1000003, 1000033, 1000037, 1000039, 1000081),
         2: (2000003, 2000029, 2000039, 2000081, 2000083),
         3: (3000017, 3000029, 3000047, 3000061, 3000073)}
NDEM = 750                                          # bending steps of the end-to-end run (the start of the
#                                                      loading, before the rollers first rebound at dt = 1.2/omega)


def run_paper(exe, cwd, variables, deck=DECK, np_=2, timeout=900):
    """mpirun -np 2 driver -in deck -var ... in cwd (root given as a variable)."""
    cmd = [*MPIRUN, "-np", str(np_), str(exe), "-in", str(deck), "-log", "none",
           "-var", "root", str(ROOT)]
    for k, v in variables.items():
        cmd += ["-var", k, str(v)]
    p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, errors="replace",
                       timeout=timeout)
    return p.returncode, p.stdout + p.stderr


def beam_vars(out_dir, seed=None, **extra):
    v = {"L": BEAM[0], "b": BEAM[1], "h": BEAM[2], "dir": out_dir}
    if seed is not None:
        for name, s in zip(("seedA", "seed1", "seed2", "seed3", "seed4"), SEEDS[seed]):
            v[name] = s
    v.update(extra)
    return v


def summary(output):
    m = re.search(r"SUMMARY particles (\d+) fraction ([0-9.e-]+) target ([0-9.]+) bonds (\d+) "
                  r"coordination ([0-9.e-]+) .* max_coordination (\d+) joining_bonds (\d+) "
                  r"parts (\d+) bnom ([0-9.e-]+) bmeas ([0-9.e-]+) hnom ([0-9.e-]+) "
                  r"hmeas ([0-9.e-]+)", output)
    assert m, output[-3000:]
    return dict(particles=int(m.group(1)), fraction=float(m.group(2)), bonds=int(m.group(4)),
                coordination=float(m.group(5)), zmax=int(m.group(6)), joining=int(m.group(7)),
                parts=int(m.group(8)), bnom=float(m.group(9)), bmeas=float(m.group(10)),
                hnom=float(m.group(11)), hmeas=float(m.group(12)))


def moduli(path):
    d = read_data(path)
    r = static.four_point_bending(Beam(d["positions"], d["radii"], d["bonds"]),
                                  params.TABLE3.replace(E_b=EB, nu_b=NUB, D_b=DB), Rollers(SPAN),
                                  Loading(steps=40), SolveOptions(nominal=BEAM[1:]), supports="hertz")
    assert r["section"]["section"] == "nominal"
    return r["E_load"], r["E_zone"]


@pytest.fixture(scope="module")
def deck_beams(exe, tmp_path_factory):
    """Three seeds of in.sample_65.5 on the small beam; the first also bends
    (NDEM steps), the others stop after the setup (nsteps 0)."""
    out = []
    for seed in SEEDS:
        d = tmp_path_factory.mktemp(f"deck{seed}")
        rc, text = run_paper(exe, d, beam_vars(d / "run", seed,
                                               nsteps=NDEM if seed == 1 else 0))
        assert rc == 0 and "ERROR" not in text, text[-4000:]
        out.append(dict(dir=d / "run", output=text, summary=summary(text)))
    return out


@pytest.fixture(scope="module")
def python_beams(tmp_path_factory):
    params = generator.load_params(ROOT / "inputs" / "sample_65.5.json")
    params.setdefault("generator", {})["flat_faces"] = True
    d = tmp_path_factory.mktemp("python")
    out = []
    for seed in SEEDS:
        res = generator.generate(params, seed=seed, scale=SCALE)
        path = d / f"beam{seed}.data"
        generator.write_outputs(res, path)
        out.append(dict(data=path, summary=res["summary"]))
    return out


def test_deck_packing_reaches_the_fraction_and_bonds_every_particle(deck_beams):
    L, b, h = BEAM
    for beam in deck_beams:
        s = beam["summary"]
        d = read_data(beam["dir"] / "beam.data")
        n = len(d["radii"])
        frac = np.sum(4 / 3 * np.pi * d["radii"] ** 3) / (L * b * h)
        print(f"deck beam: {n} particles, fraction {s['fraction']:.5f} (data file "
              f"{frac:.5f}, target {PHI}), coordination {s['coordination']:.4f}, "
              f"most bonds on one particle {s['zmax']}, joining bonds {s['joining']}")
        assert abs(s["fraction"] - PHI) <= 0.005 and abs(frac - PHI) <= 0.005
        assert n == s["particles"] and len(d["bonds"]) == s["bonds"]
        assert abs(s["coordination"] - 6) <= 0.01
        # no loose particles: every particle bonded, one connected network
        coord = np.bincount(d["bonds"].ravel(), minlength=n)
        assert coord.min() >= 1 and coord.max() == s["zmax"]
        ncomp, _ = connected_components(
            coo_matrix((np.ones(len(d["bonds"])), (d["bonds"][:, 0], d["bonds"][:, 1])),
                       shape=(n, n)), directed=False)
        assert ncomp == 1 and s["parts"] == 1
        # all four size fractions
        assert list(np.unique(np.round(2 * d["radii"] * 1e6))) == [20, 26, 32, 40]
        # flat faces: rigid walls at y = 0, b and z = 0, h hold every particle
        # inside (a particle pressed into a face moves the outer fibre out and
        # stiffens the bent beam), so the particles' extents are the nominal
        # section; the beam ends are cut (particles protrude there by up to a radius)
        x, r = d["positions"], d["radii"]
        assert (s["bnom"], s["hnom"]) == pytest.approx((b, h), rel=1e-9)
        for axis, size in ((1, b), (2, h)):
            pen = np.r_[r - x[:, axis], x[:, axis] + r - size]
            assert pen.max() <= 1e-9 * size, (axis, pen.max())
        assert (s["bmeas"], s["hmeas"]) == pytest.approx((b, h), rel=1e-6)
        assert np.min(x[:, 0] - r) < -0.5 * r.min() or np.max(x[:, 0] + r) > L + 0.5 * r.min()


def test_deck_and_python_beams_have_the_same_modulus(deck_beams, python_beams):
    """One recipe (PSD, fraction, coordination, flat faces, nominal
    section), two generators: the means of three seeds each are one
    material's, in E (eq. 6) and in the moment-zone E: within the packing
    scatter (2 standard errors of the difference) and within 4 %. A die
    pressing along the beam axis only, between Hertz walls the particles
    press into, made the deck's beams 6-7 % stiffer (2.7 standard errors;
    doc/VERIFICATION.md, "The two routes to a paper beam")."""
    deck = np.array([moduli(b["dir"] / "beam.data") for b in deck_beams])
    py = np.array([moduli(b["data"]) for b in python_beams])
    for p in python_beams:
        s = p["summary"]
        assert abs(s["copper_vol_fraction"] - PHI) <= 0.005
        assert abs(s["mean_coordination"] - 6) <= 0.01
    for k, name in enumerate(("E eq. (6) at the rows", "E moment zone")):
        md, mp = deck[:, k].mean(), py[:, k].mean()
        sd, sp = deck[:, k].std(ddof=1), py[:, k].std(ddof=1)
        se = math.sqrt(sd ** 2 / len(deck) + sp ** 2 / len(py))
        print(f"{name}: deck {md / 1e9:.3f} +- {sd / 1e9:.3f} GPa "
              f"({', '.join(f'{v / 1e9:.3f}' for v in deck[:, k])}), python "
              f"{mp / 1e9:.3f} +- {sp / 1e9:.3f} GPa "
              f"({', '.join(f'{v / 1e9:.3f}' for v in py[:, k])}), "
              f"difference {(md - mp) / 1e9:+.3f} GPa = {(md - mp) / se:+.2f} standard errors")
        assert abs(md - mp) < 2 * se and abs(md / mp - 1) < 0.04


def check_bending_run(run_dir, nsteps, particles):
    info = json.loads((run_dir / "run.json").read_text())
    v = info["vars"]
    assert info["particles"] == particles and v["nsteps"] == nsteps
    # rollers: span and load points as the deck says, centred on the beam
    assert v["xl2"] - v["xl1"] == pytest.approx(SPAN, rel=1e-9)
    assert v["xu2"] - v["xu1"] == pytest.approx(SPAN / 2, rel=1e-9)
    assert 0.5 * (v["xl1"] + v["xl2"]) == pytest.approx(info["section_x"][1], rel=1e-9)
    assert all(info["rows"][k] > 0 for k in ("sup1", "sup2", "load1", "load2"))
    # the paper decks' accelerated default: masses x 9, the time step of the real masses x 3
    assert info["mass_scale"] == 9
    assert v["dt"] == pytest.approx(info["dt_run"]) and info["dt_run"] == pytest.approx(3 * info["dt_real"])
    # the time step of the real masses: the deck's bond bound at the package's safety factor
    assert info["dt_real"] == pytest.approx(info["dt_bond_bound"]) and 0 < info["dt_real"] <= 6e-9
    deck = (ROOT / "examples" / "paper" / "in.paper").read_text()
    assert re.search(r"^variable\s+safety\s+index\s+(\S+)", deck, re.M).group(1) == f"{params.TIMESTEP_SAFETY:g}"
    _, c = bending.load(run_dir)
    last = (nsteps // v["every"]) * v["every"]
    assert len(c["step"]) == nsteps // v["every"] and c["step"][-1] == last
    # the rollers start just touching (load from the first output on), move
    # down at vload; the beam carries load on the upper and the lower rollers
    assert c["droll"][-1] == pytest.approx(last * v["dt"] * v["vload"], rel=1e-6)
    assert 0 < c["F"][0] < c["F"][-1] and c["Fsup"].max() > 0 and c["broken"][-1] == 0
    res = bending.analyse_dir(run_dir)
    assert np.isfinite(res["E_zone"]) and res["particles"] == particles
    # eq. (6) with the nominal section (the deck's b, h), the extents beside it
    assert res["section"]["section"] == "nominal"
    assert (res["b"], res["h"]) == pytest.approx(BEAM[1:], rel=1e-9)
    assert res["section"]["measured"] == pytest.approx({"b": info["b"], "h": info["h"]})
    return info, c


def test_deck_route_bends_the_generated_beam_on_2_ranks(deck_beams):
    beam = deck_beams[0]
    info, c = check_bending_run(beam["dir"], NDEM, beam["summary"]["particles"])
    assert info["source"] == "deck" and info["bonds"] == beam["summary"]["bonds"]
    assert info["zmax"] == beam["summary"]["zmax"]
    print(f"deck route: {info['particles']} particles, dt {info['vars']['dt']:.3e} s, "
          f"{NDEM} steps, roller travel {c['droll'][-1] * 1e9:.2f} nm, "
          f"F {c['F'][-1] * 1e3:.4f} mN")


def test_python_source_reads_a_generator_file(exe, tmp_path, python_beams):
    beam = python_beams[0]
    n = 600
    rc, text = run_paper(exe, tmp_path, beam_vars(tmp_path / "run", source="python",
                                                  data=beam["data"], nsteps=n))
    assert rc == 0 and "ERROR" not in text, text[-4000:]
    assert "in.generate_beam" not in text        # no generation in this route
    info, _ = check_bending_run(tmp_path / "run", n, beam["summary"]["particles"])
    assert info["source"] == "python" and info["bonds"] == beam["summary"]["bonds"]
    assert info["zmax"] == 16                    # the default bound of this route


TINY = {"L": 0.3e-3, "b": 0.1e-3, "h": 0.1e-3}     # about 190 particles


def test_unreachable_coordination_stops_the_deck(exe, tmp_path):
    rc, text = run_paper(exe, tmp_path, dict(TINY, dir=tmp_path / "run", Z=12))
    assert "ERROR" in text and "target coordination 12 is not reachable" in text
    assert not (tmp_path / "run" / "run.json").exists()


def test_unknown_source_is_an_error(exe, tmp_path):
    rc, text = run_paper(exe, tmp_path, dict(TINY, dir=tmp_path / "run", source="pyhton"))
    assert "ERROR" in text and "in.source_pyhton" in text
    assert not (tmp_path / "run" / "run.json").exists()


def test_python_source_without_data_file_is_an_error(exe, tmp_path):
    rc, text = run_paper(exe, tmp_path, dict(TINY, dir=tmp_path / "run", source="python",
                                             data=tmp_path / "missing.data"))
    assert "ERROR" in text and "missing.data" in text
