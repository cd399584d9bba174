"""Beam generator invariants (liggghts_bpm.generator, `bpm generate`) on scaled-down beams.

The checks recompute everything from the returned arrays (positions, radii,
bonds), not from the generator's own summary."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from liggghts_bpm import generator as gb

ROOT = Path(__file__).resolve().parents[1]

INPUTS = ROOT / "inputs"
SCALE = 0.5          # ~2,000 particles: 2.1 mm x 128 um x 118 um
# stated overlap bounds (overlap / smaller diameter), see inputs/README.md
MAX_OVERLAP = {0.655: 0.01, 0.69: 0.045}
MEAN_OVERLAP = {0.655: 0.005, 0.69: 0.02}


def params(name):
    return gb.load_params(INPUTS / f"sample_{name}.json")


@pytest.fixture(scope="module")
def beam655():
    return gb.generate(params("65.5"), seed=1, scale=SCALE)


@pytest.fixture(scope="module")
def beam69():
    return gb.generate(params("69"), seed=3, scale=SCALE)


def overlaps(x, r):
    tree = cKDTree(x)
    p = tree.query_pairs(2 * r.max(), output_type="ndarray")
    d = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1)
    ov = r[p[:, 0]] + r[p[:, 1]] - d
    rel = ov / (2 * np.minimum(r[p[:, 0]], r[p[:, 1]]))
    return rel[rel > 0]


def check_beam(res, prm, scale, max_overlap, mean_overlap):
    x, r, b = res["positions"], res["radii"], res["bonds"]
    n = len(x)
    box = np.array([prm["beam"]["length"], prm["beam"]["width"],
                    prm["beam"]["height"]]) * scale
    # copper fraction of the box (whole particles, centres in the box)
    phi = np.sum(4 / 3 * np.pi * r ** 3) / np.prod(box)
    assert abs(phi - prm["copper_vol_fraction"]) <= 0.005, phi
    # every centre inside the box; protrusion through a face at most r
    assert np.all(x >= 0) and np.all(x <= box), "particle centre outside the beam box"
    # overlaps
    rel = overlaps(x, r)
    assert rel.max() < max_overlap, rel.max()
    assert rel.mean() < mean_overlap, rel.mean()
    # bonds: no self bonds, no duplicates (either order), owner first, valid ids
    assert b.shape[1] == 2 and b.min() >= 0 and b.max() < n
    assert np.all(b[:, 0] != b[:, 1]), "self bond"
    key = np.sort(b, axis=1)
    assert len(np.unique(key, axis=0)) == len(b), "duplicate bond"
    # coordination
    z = np.bincount(b.ravel(), minlength=n)
    assert abs(z.mean() - prm["bonds"]["target_coordination"]) <= 0.1, z.mean()
    assert z.min() >= 1, "particle without bond"
    # one connected component
    ncomp, _ = connected_components(
        coo_matrix((np.ones(len(b)), (b[:, 0], b[:, 1])), shape=(n, n)), directed=False)
    assert ncomp == 1, f"{ncomp} components"
    # bonds join neighbours (surface gap below the smallest diameter; the
    # joining bonds of rattlers are the longest), 'length surface' L0 > 0
    dist = np.linalg.norm(x[b[:, 0]] - x[b[:, 1]], axis=1)
    gap = dist - r[b[:, 0]] - r[b[:, 1]]
    assert gap.max() < 2 * r.min(), gap.max()
    assert np.median(gap) < 0.02 * 2 * r.min(), np.median(gap)
    rb = np.minimum(prm["bonds"]["D_b"], 2 * np.minimum(r[b[:, 0]], r[b[:, 1]])) / 2
    L0 = dist - np.sqrt(r[b[:, 0]] ** 2 - rb ** 2) - np.sqrt(r[b[:, 1]] ** 2 - rb ** 2)
    assert L0.min() > 0
    # PSD: count shares as specified (largest remainder: within 1 particle)
    d_spec, p_spec = gb.psd_number_shares(prm["psd"])
    counts = np.array([np.sum(np.isclose(2 * r, dk)) for dk in d_spec])
    assert counts.sum() == n, "particle with a diameter outside the fractions"
    assert np.all(np.abs(counts - p_spec * n) <= 1), (counts, p_spec * n)
    return rel, z


def test_calibration_sample_invariants(beam655):
    rel, z = check_beam(beam655, params("65.5"), SCALE, MAX_OVERLAP[0.655],
                        MEAN_OVERLAP[0.655])
    s = beam655["summary"]
    assert s["particles"] == len(beam655["radii"])
    assert s["overlaps"]["max_rel"] == pytest.approx(rel.max())
    assert s["mean_coordination"] == pytest.approx(z.mean())
    assert s["connectivity"]["components"] == 1
    assert 1500 < s["particles"] < 2500


def test_69_percent_sample_invariants(beam69):
    check_beam(beam69, params("69"), SCALE, MAX_OVERLAP[0.69], MEAN_OVERLAP[0.69])


def test_same_seed_reproduces_other_seed_differs(beam655, cli_run):
    """The CLI run (same seed, separate process) gives the same beam; another
    seed gives another packing with the same counts."""
    atoms, bonds, _ = cli_run
    assert np.array_equal(atoms[:, 2:5], beam655["positions"])   # %r round-trips exactly
    assert np.array_equal(atoms[:, 5], 2 * beam655["radii"])
    assert np.array_equal(bonds[:, 2:] - 1, beam655["bonds"])
    other = gb.generate(params("65.5"), seed=2, scale=SCALE)
    assert len(other["radii"]) == len(beam655["radii"])     # same count, new packing
    assert not np.allclose(other["positions"], beam655["positions"])
    assert not np.array_equal(other["bonds"], beam655["bonds"])


def test_full_scale_counts_and_psd_against_table4():
    """Table 4's counts and the 30 um (volume-weighted) mean diameter hold
    for the chosen PSD at full scale, without packing. The PSD's mean volume
    comes from the calibration sample, so the neighbouring Table 4 samples
    (64, 67 %) must come within 1 %; the table's ends (62, 69 %) depart from
    one powder by 3-3.5 % (inputs/README.md)."""
    tolerance = {"62": 0.035, "64": 0.01, "65.5": 0.01, "67": 0.01, "69": 0.035}
    for name in ("62", "64", "65.5", "67", "69"):
        prm = params(name)
        _, box, d, p, n, counts = gb.particle_counts(prm, 1.0)
        assert abs(n / prm["table4_particles"] - 1) < tolerance[name], (name, n)
        phi = np.sum(counts * np.pi / 6 * d ** 3) / np.prod(box)
        assert abs(phi - prm["copper_vol_fraction"]) < 1e-4
        m = gb.psd_moments(d, p)
        assert m["d43_volume_weighted_mean"] == pytest.approx(30e-6, abs=0.05e-6)
        assert np.all((d >= 6e-6) & (d <= 40e-6)) and len(d) == 4
        assert abs(prm["polymer_vol_fraction"] + prm["porosity"]
                   + prm["copper_vol_fraction"] - 1) < 1e-9


def test_calibration_count_interpolates_its_table4_neighbours():
    """65.5 % is not in Table 4: its count is the linear interpolation in
    vol% between the 64 % and 67 % samples' counts."""
    lo, mid, hi = params("64"), params("65.5"), params("67")
    t = (mid["copper_vol_fraction"] - lo["copper_vol_fraction"]) / (
        hi["copper_vol_fraction"] - lo["copper_vol_fraction"])
    expect = lo["table4_particles"] + t * (hi["table4_particles"] - lo["table4_particles"])
    assert abs(mid["table4_particles"] - expect) <= 0.5


def test_select_bonds_joins_components_and_keeps_count():
    """Two dense clusters far apart: the smallest gaps alone leave two
    components; the spanning tree adds the bridge and drops the largest
    greedy gap so the count is still round(Z N / 2)."""
    rng = np.random.default_rng(0)
    a = rng.random((40, 3))
    b = rng.random((40, 3)) + [10.0, 0, 0]
    x = np.vstack([a, b])
    tree = cKDTree(x)
    p = tree.query_pairs(20.0, output_type="ndarray")
    gap = np.linalg.norm(x[p[:, 0]] - x[p[:, 1]], axis=1)
    o = np.argsort(gap)
    ci, cj = p[o, 0], p[o, 1]
    sel, info = gb.select_bonds(len(x), ci, cj, 6.0)
    assert len(sel) == 240 and len(np.unique(sel)) == 240
    assert info["components_of_smallest_gaps"] >= 2
    assert info["joining_bonds"] == info["components_of_smallest_gaps"] - 1
    bi, bj = ci[sel], cj[sel]
    ncomp, _ = connected_components(
        coo_matrix((np.ones(len(sel)), (bi, bj)), shape=(80, 80)), directed=False)
    assert ncomp == 1
    assert np.sum((bi < 40) != (bj < 40)) == 1        # exactly one bridge


def test_ratio_rule_bond_types():
    prm = params("65.5")
    prm["bonds"]["diameter_rule"] = "ratio"
    prm["bonds"]["diameter_ratio"] = 1.2
    res = gb.generate(prm, seed=5, scale=[0.25, 0.4, 0.4])
    r, b, t = res["radii"], res["bonds"], res["bond_types"]
    d_spec, _ = gb.psd_number_shares(prm["psd"])
    rmin = np.minimum(r[b[:, 0]], r[b[:, 1]])
    # type k = fraction of the smaller particle; D_b(k) = ratio * r_k
    assert np.allclose(d_spec[t - 1] / 2, rmin)
    types = res["summary"]["bond_types"]
    assert [ty["D_b"] for ty in types] == pytest.approx(list(1.2 * d_spec / 2))
    assert res["n_bond_types"] == 4


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """The command line on the calibration sample at SCALE, seed 1: parsed
    Atoms, Bonds, the summary and the data file's lines."""
    tmp = tmp_path_factory.mktemp("cli")
    data, summ = tmp / "beam.data", tmp / "beam.json"
    proc = subprocess.run(
        [str(ROOT / "tools/bpm"), "generate", "--params",
         str(INPUTS / "sample_65.5.json"), "--out", str(data), "--summary", str(summ),
         "--seed", "1", "--scale", str(SCALE), "--extra-bonds-per-atom", "2", "--quiet"],
        capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(summ.read_text())
    lines = data.read_text().splitlines()
    n, m = s["particles"], s["bonds"]
    i = lines.index("Atoms")
    atoms = np.array([[float(v) for v in ln.split()] for ln in lines[i + 2:i + 2 + n]])
    k = lines.index("Bonds")
    bonds = np.array([[int(v) for v in ln.split()] for ln in lines[k + 2:k + 2 + m]])
    return atoms, bonds, (s, lines)


def test_cli_writes_data_file_and_summary(beam655, cli_run):
    atoms, bonds, (s, lines) = cli_run
    n, m = len(beam655["radii"]), len(beam655["bonds"])
    assert s["particles"] == n and s["bonds"] == m and s["seed"] == 1
    assert f"{n} atoms" in lines and f"{m} bonds" in lines
    assert "2 extra bond per atom" in lines and "1 bond types" in lines
    assert len(atoms) == n and len(bonds) == m
    assert np.array_equal(atoms[:, 0], np.arange(1, n + 1))
    assert np.all(atoms[:, 6] == 8930.0) and np.all(atoms[:, 1] == 1)
    assert np.all(atoms[:, 7] == 1) and np.all(bonds[:, 1] == 1)
    # the data box holds the beam box
    box = np.array([[float(v) for v in ln.split()[:2]] for ln in lines
                    if ln.endswith(("lo xhi", "lo yhi", "lo zhi"))])
    assert np.all(box[:, 0] <= 0) and np.all(box[:, 1] >= np.array(s["box"])[:, 1])


def test_checks_catch_corrupted_beams(beam655):
    """The invariant checks fail on beams that break them."""
    prm = params("65.5")
    good = dict(beam655)

    def corrupted(**kw):
        bad = dict(good)
        bad.update(kw)
        with pytest.raises(AssertionError):
            check_beam(bad, prm, SCALE, MAX_OVERLAP[0.655], MEAN_OVERLAP[0.655])

    b = good["bonds"]
    corrupted(bonds=np.vstack([b, b[:1]]))                       # duplicate bond
    corrupted(bonds=np.vstack([b, b[:1, ::-1]]))                 # duplicate, other order
    corrupted(bonds=np.vstack([b, [[3, 3]]]))                    # self bond
    # cut the particles with the largest x from the rest: two components
    x = good["positions"]
    right = x[:, 0] > np.quantile(x[:, 0], 0.9)
    corrupted(bonds=b[right[b[:, 0]] == right[b[:, 1]]])
    corrupted(bonds=b[: int(0.9 * len(b))])                      # coordination too low
    moved = x.copy()
    moved[0, 2] = -1e-6                                          # centre below the beam
    corrupted(positions=moved)
    squeezed = x.copy()
    i, j = b[0]
    squeezed[j] = x[i] + 0.9 * (x[j] - x[i])                     # a 10 % overlap
    corrupted(positions=squeezed)
    corrupted(radii=good["radii"] * 1.02)                        # fraction 4 % high


def test_flat_faces_keep_particles_inside_all_four_long_faces(beam655):
    """--flat-faces: rigid walls at y = 0, b and z = 0, h (the four long
    faces), so rollers meet a flat row and the section from the particles'
    extents (what a caliper reads) is the nominal one within 2 %; the
    default cut packing protrudes by up to a radius (the test can fail)."""
    prm = params("65.5")
    prm.setdefault("generator", {})["flat_faces"] = True
    flat = gb.generate(prm, seed=1, scale=SCALE)
    nominal = {1: prm["beam"]["width"] * SCALE, 2: prm["beam"]["height"] * SCALE}
    for res, inside in ((flat, True), (beam655, False)):
        x, r = res["positions"], res["radii"]
        tol = 1e-3 * r.min()                     # rigid walls: no overlap with a face
        for axis, size in nominal.items():
            lo, hi = np.min(x[:, axis] - r), np.max(x[:, axis] + r) - size
            extent = np.max(x[:, axis] + r) - np.min(x[:, axis] - r)
            if inside:
                assert lo > -tol and hi < tol, (axis, lo, hi)
                assert abs(extent / size - 1) < 0.02, (axis, extent, size)
            else:
                assert lo < -0.5 * r.min() or hi > 0.5 * r.min()
                assert extent / size - 1 > 0.05, (axis, extent, size)
    # x stays periodic and cut at the ends: centres inside, particles protrude
    x, r = flat["positions"], flat["radii"]
    length = prm["beam"]["length"] * SCALE
    assert np.all(x[:, 0] >= 0) and np.all(x[:, 0] <= length)
    assert np.min(x[:, 0] - r) < -0.5 * r.min() or np.max(x[:, 0] + r) > length + 0.5 * r.min()
    # copper fraction of the nominal box, from the arrays
    phi = np.sum(4 / 3 * np.pi * r ** 3) / (length * nominal[1] * nominal[2])
    assert abs(phi - prm["copper_vol_fraction"]) < 0.005, phi
    s = flat["summary"]
    assert s["flat_faces"] and s["section"]["nominal"] == {"b": nominal[1], "h": nominal[2]}
    for k, axis in (("b", 1), ("h", 2)):
        ext = np.max(x[:, axis] + r) - np.min(x[:, axis] - r)
        assert s["section"]["measured"][k] == pytest.approx(ext, rel=1e-12)
        assert s["section"]["ratio_measured_to_nominal"][k] == pytest.approx(ext / nominal[axis])
    assert abs(s["mean_coordination"] - 6.0) < 0.1 and s["connectivity"]["components"] == 1
