"""fix bond/create/musen: bonds between neighbouring particles made in the
deck. Target coordination, gap window, no duplicates, the exact bond set of
a global smallest-gap selection, the same bonds on 1 and 2 MPI ranks (also
across periodic boundaries), 'connect yes' (spanning tree: every atom
bonded into one network, exact set), bonds that carry the load of the bond
style, diameter rules, bad input, and the in-deck generation example.

BPM_DRIVER=path runs the decks with another build of the driver (default:
build/liggghts-bpm, built once)."""
import math
import re

import numpy as np
import pytest

from conftest import DRIVER, ROOT, deck_head, run_deck
from liggghts_bpm.io import DataFile, read_data, write_data

R0 = 10e-6
DB = 15e-6
E, NU = 6e9, 0.3
COEFF = f"1 {E} {NU} 150e6 150e6 {DB}"
GMIN, GMAX = -1e-6, 4e-6


# ---------------------------------------------------------------------------
# samples


def fcc(n=(4, 4, 8), dnn=2 * R0 * 1.03, jitter=0.4e-6, rel_spread=0.1, seed=1,
        periodic=False):
    """Jittered FCC packing (nearest-neighbour distance dnn) of spheres with
    radii R0 (1 - rel_spread .. 1)."""
    rng = np.random.default_rng(seed)
    a = dnn * math.sqrt(2)
    base = np.array([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]])
    cells = np.array([(i, j, k) for i in range(n[0]) for j in range(n[1])
                      for k in range(n[2])], dtype=float)
    x = ((cells[:, None, :] + base[None, :, :]) * a).reshape(-1, 3)
    x = x + rng.normal(0, jitter, x.shape) + 0.25 * a
    r = R0 * rng.uniform(1 - rel_spread, 1, len(x)) if rel_spread else np.full(len(x), R0)
    if periodic:
        box = [(0.0, n[d] * a) for d in range(3)]
        for d in range(3):
            x[:, d] %= n[d] * a
    else:
        lo, hi = x.min(0) - 3 * R0, x.max(0) + 3 * R0
        box = list(zip(lo, hi))
    return x, r, box


def write_sample(path, x, r, box, extra=14, n_bond_types=1):
    write_data(path, DataFile(x, 2 * r, 8930.0, [], box=box, n_bond_types=n_bond_types,
               extra_bonds_per_atom=extra))


def owner_first(ri, rj, ti, tj):
    """The atom that stores the bond (fix bond/create/musen's rule)."""
    if ri != rj:
        return ri < rj
    return (ti < tj) if ((ti ^ tj) & 1) == 0 else (ti > tj)


def reference_pairs(x, r, gmin, gmax, box=None, periodic=False):
    """All pairs in the gap window as (gap, owner id, partner id), the gap
    computed the way the fix does (owner first)."""
    n = len(x)
    out = []
    L = np.array([hi - lo for lo, hi in box]) if periodic else None
    for i in range(n):
        d = x[i] - x[i + 1:]
        if periodic:
            d -= L * np.round(d / L)
        dist = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
        for k in np.nonzero(dist - r[i] - r[i + 1:] <= gmax + 1e-12)[0]:
            j = i + 1 + k
            ti, tj = i + 1, j + 1
            if owner_first(r[i], r[j], ti, tj):
                g = dist[k] - r[i] - r[j]
                out.append((g, ti, tj))
            else:
                g = dist[k] - r[j] - r[i]
                out.append((g, tj, ti))
    return sorted(p for p in out if gmin <= p[0] <= gmax)


def bond_deck(data, fix_args, head=None, extra="", style="musen/elastic",
              coeff=COEFF, out="out.data"):
    musen = style.startswith("musen/elastic")
    compute = ("compute         b all bond/musen\n"
               "thermo_style    custom step atoms f_bc[1] f_bc[2] c_b[1] c_b[3]"
               if musen else "thermo_style    custom step atoms f_bc[1] f_bc[2]")
    return (head or deck_head(data, cutoff=6e-5, skin=2e-6)) + f"""
bond_style      {style}
bond_coeff      {coeff}
pair_style      none
fix             bc all bond/create/musen {fix_args}
{extra}
fix             integ all nve/sphere
timestep        1e-9
{compute}
thermo          1
run             0
write_data      {out}
"""


def bond_set(path, ordered=False):
    d = read_data(path)
    ids = d["ids"][d["bonds"]]
    pairs = [tuple(p) for p in (ids if ordered else np.sort(ids, axis=1))]
    return d, pairs


def report(output):
    m = re.search(r"fix bond/create/musen: (\d+) bonds of type \d+ created between "
                  r"(\d+) atoms", output)
    z = re.search(r"mean coordination ([0-9.]+)", output)
    h = re.search(r"coordination histogram \(bonds per atom: atoms\):((?: \d+:\d+)+)",
                  output)
    hist = {int(a): int(b) for a, b in (t.split(":") for t in h.group(1).split())}
    return int(m.group(1)), int(m.group(2)), float(z.group(1)), hist


# ---------------------------------------------------------------------------
# coordination, gap window, duplicates, exact selection


@pytest.mark.parametrize("z_target", [4.0, 6.0, 6.5])
def test_coordination_target_gap_limit_and_exact_selection(exe, tmp_path, z_target):
    x, r, box = fcc()
    write_sample(tmp_path / "s.data", x, r, box)
    res = run_deck(tmp_path, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} "
                                       f"coordination {z_target}"), executable=exe)
    n = len(x)
    nb_expected = math.ceil(z_target * n / 2)
    d, pairs = bond_set(tmp_path / "out.data", ordered=True)
    # count, mean coordination within 0.1 of the target, the fix's report
    assert len(pairs) == nb_expected
    z = 2 * len(pairs) / n
    assert abs(z - z_target) <= 0.1
    created, natoms, z_rep, hist = report(res.output)
    assert (created, natoms) == (nb_expected, n) and abs(z_rep - z) < 1e-4
    coord = np.bincount(np.array(pairs).ravel(), minlength=n + 1)[1:]
    assert hist == {k: int(v) for k, v in enumerate(np.bincount(coord))}
    th = res.thermo()
    assert th["bc[1]"][-1] == nb_expected and abs(th["bc[2]"][-1] - z) < 1e-9
    assert th["b[1]"][-1] == nb_expected and th["b[3]"][-1] == 0.0   # L0 at the bonded state
    # no duplicates, no self bonds, all gaps inside the window
    unordered = {tuple(sorted(p)) for p in pairs}
    assert len(unordered) == len(pairs) and all(a != b for a, b in pairs)
    xi, xj = d["positions"][d["bonds"][:, 0]], d["positions"][d["bonds"][:, 1]]
    ri, rj = d["radii"][d["bonds"][:, 0]], d["radii"][d["bonds"][:, 1]]
    gap = np.linalg.norm(xi - xj, axis=1) - ri - rj
    assert gap.min() >= GMIN - 1e-15 and gap.max() <= GMAX + 1e-15
    # the owner (first atom) is the smaller particle
    assert np.all(ri <= rj)
    # exactly the nb smallest gaps of all pairs in the window (ties by IDs)
    ref = reference_pairs(x, r, GMIN, GMAX)
    assert set(pairs) == {(a, b) for _, a, b in ref[:nb_expected]}
    # and strictly more than what a smaller target would take
    assert gap.max() <= ref[nb_expected - 1][0] + 1e-18


def test_without_coordination_bonds_every_pair_in_the_window(exe, tmp_path):
    x, r, box = fcc(n=(3, 3, 4))
    write_sample(tmp_path / "s.data", x, r, box, extra=16)
    g0, g1 = 0.0, 1.0e-6
    run_deck(tmp_path, bond_deck("s.data", f"btype 1 gap {g0} {g1}"), executable=exe)
    _, pairs = bond_set(tmp_path / "out.data", ordered=True)
    ref = reference_pairs(x, r, g0, g1)
    assert len(ref) > 50
    assert sorted(pairs) == sorted((a, b) for _, a, b in ref)


def test_equal_radii_ties_and_slot_balance(exe, tmp_path):
    """Monodisperse lattice without jitter: many equal gaps (ties broken by the
    atom IDs, identically on 1 and 2 ranks); the parity rule spreads the bonds
    over the slots (an FCC atom has 12 neighbours, owns about 6)."""
    x, r, box = fcc(n=(3, 3, 6), jitter=0.0, rel_spread=0.0)
    write_sample(tmp_path / "s.data", x, r, box, extra=9)
    sets = {}
    for np_ in (1, 2):
        d = tmp_path / f"np{np_}"
        d.mkdir()
        (d / "s.data").write_text((tmp_path / "s.data").read_text())
        head = deck_head("s.data", cutoff=6e-5, skin=2e-6,
                         processors="processors 1 1 2" if np_ == 2 else "")
        res = run_deck(d, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} coordination 5",
                                    head=head), np_=np_, executable=exe)
        _, sets[np_] = bond_set(d / "out.data", ordered=True)
        slots = int(re.search(r"at most (\d+) used on one atom", res.output).group(1))
        assert slots <= 9
    assert len(sets[1]) == math.ceil(5 * len(x) / 2)
    assert sorted(sets[1]) == sorted(sets[2])


@pytest.mark.parametrize("boundary", ["f f f", "p p p"])
def test_same_bonds_on_1_and_2_ranks(exe, tmp_path, boundary):
    periodic = boundary == "p p p"
    x, r, box = fcc(n=(4, 4, 6), periodic=periodic, seed=3)
    write_sample(tmp_path / "s.data", x, r, box)
    sets, outputs = {}, {}
    for np_ in (1, 2):
        d = tmp_path / f"np{np_}"
        d.mkdir()
        (d / "s.data").write_text((tmp_path / "s.data").read_text())
        head = deck_head("s.data", boundary=boundary, cutoff=6e-5, skin=2e-6,
                         processors="processors 1 1 2" if np_ == 2 else "")
        res = run_deck(d, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} coordination 6",
                                    head=head), np_=np_, executable=exe)
        _, sets[np_] = bond_set(d / "out.data", ordered=True)
        outputs[np_] = report(res.output)
    assert sorted(sets[1]) == sorted(sets[2])
    assert outputs[1] == outputs[2]
    # some bonds join atoms of the two processors (z below / above the middle)
    zmid = 0.5 * (box[2][0] + box[2][1])
    below = {i + 1 for i in np.nonzero(x[:, 2] < zmid)[0]}
    assert sum((a in below) != (b in below) for a, b in sets[2]) > 20
    n = len(x)
    assert len(sets[1]) == math.ceil(3 * n)
    if periodic:
        # bonds across the periodic faces exist and are stored once
        d = read_data(tmp_path / "np2" / "out.data")
        L = np.array([hi - lo for lo, hi in d["box"]])
        dx = d["positions"][d["bonds"][:, 0]] - d["positions"][d["bonds"][:, 1]]
        assert np.any(np.abs(dx) > 0.5 * L)
        dx -= L * np.round(dx / L)
        gap = (np.linalg.norm(dx, axis=1) - d["radii"][d["bonds"][:, 0]]
               - d["radii"][d["bonds"][:, 1]])
        assert gap.min() >= GMIN - 1e-15 and gap.max() <= GMAX + 1e-15
        ref = reference_pairs(x, r, GMIN, GMAX, box=box, periodic=True)
        # the same selection up to round-off of the periodic shift
        common = len(set(sets[1]) & {(a, b) for _, a, b in ref[:len(sets[1])]})
        assert common >= len(sets[1]) - 2


@pytest.mark.parametrize("np_", [1, 2])
def test_existing_bonds_are_not_duplicated(exe, tmp_path, np_):
    """Bonds from the data file (stored on either atom: on 2 ranks the partner
    may be a ghost, found through the special list) and bonds of an earlier
    bond/create/musen are skipped; a second fix adds only new pairs."""
    x, r, box = fcc(n=(3, 3, 3))
    ref = reference_pairs(x, r, GMIN, GMAX)
    # every 3rd of the 200 closest pairs, stored on the atom the fix would not use
    given = [(b - 1, a - 1) for _, a, b in ref[:200:3]]
    write_data(tmp_path / "s.data", DataFile(x, 2 * r, 8930.0, given, box=box,
               extra_bonds_per_atom=14))
    head = deck_head("s.data", cutoff=6e-5, skin=2e-6,
                     processors="processors 1 1 2" if np_ == 2 else "")
    deck = head + f"""
bond_style      musen/elastic
bond_coeff      {COEFF}
pair_style      none
fix             bc all bond/create/musen btype 1 gap {GMIN} 1e-6
run             0
unfix           bc
fix             bc2 all bond/create/musen btype 1 gap {GMIN} {GMAX}
run             0
write_data      out.data
"""
    res = run_deck(tmp_path, deck, np_=np_, executable=exe)
    _, pairs = bond_set(tmp_path / "out.data")
    assert len(set(pairs)) == len(pairs) == len(ref)
    counts = [int(c) for c in re.findall(r"(\d+) bonds of type 1 created", res.output)]
    n1 = sum(1 for g, _, _ in ref if g <= 1e-6)
    given_1 = sum(1 for k in range(0, 200, 3) if ref[k][0] <= 1e-6)
    assert counts == [n1 - given_1, len(ref) - n1 - (len(given) - given_1)]


# ---------------------------------------------------------------------------
# connect yes: spanning tree of the candidates, every atom in one network


def connect_reference(ref, n, nb):
    """The fix's 'connect yes' selection from the gap-ordered candidates
    (gap, owner, partner): Kruskal's spanning tree in that order, its edges
    beyond the nb smallest gaps replace the largest-gap others."""
    parent = list(range(n + 1))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    in_tree = []
    for _, a, b in ref:
        ra, rb = find(a), find(b)
        in_tree.append(ra != rb)
        if ra != rb:
            parent[rb] = ra
    take = [k < nb or t for k, t in enumerate(in_tree)]
    njoin = sum(1 for k, t in enumerate(in_tree) if k >= nb and t)
    dropped = 0
    for k in range(min(nb, len(ref)) - 1, -1, -1):
        if dropped == njoin:
            break
        if not in_tree[k]:
            take[k] = False
            dropped += 1
    return {(a, b) for (_, a, b), t in zip(ref, take) if t}, njoin


def parts(pairs, n):
    """Connected parts of atoms 1..n joined by pairs."""
    parent = list(range(n + 1))

    def find(a):
        while parent[a] != a:
            a = parent[a]
        return a

    for a, b in pairs:
        parent[find(a)] = find(b)
    return len({find(a) for a in range(1, n + 1)})


def loose_sample(seed=5):
    """Jittered lattice in which every 7th atom is shrunk: its gaps to all
    neighbours (about 3 um) are larger than those of the others (about
    1.6 um), so the smallest gaps leave it without a bond."""
    x, r, box = fcc(n=(3, 3, 4), seed=seed)
    shrunk = np.arange(0, len(x), 7)
    r = r.copy()
    r[shrunk] = 0.8 * R0
    return x, r, box, shrunk


@pytest.mark.parametrize("np_", [1, 2])
def test_connect_bonds_every_atom_into_one_network(exe, tmp_path, np_):
    x, r, box, shrunk = loose_sample()
    n, z_target = len(x), 4.0
    nb = math.ceil(z_target * n / 2)
    ref = reference_pairs(x, r, GMIN, GMAX)
    greedy = {(a, b) for _, a, b in ref[:nb]}
    coord_greedy = np.bincount(np.array(list(greedy)).ravel(), minlength=n + 1)[1:]
    isolated = int(np.sum(coord_greedy == 0))
    assert isolated >= 10 and parts(greedy, n) > isolated     # the case to fix
    write_sample(tmp_path / "s.data", x, r, box)
    head = deck_head("s.data", cutoff=6e-5, skin=2e-6,
                     processors="processors 1 1 2" if np_ == 2 else "")
    deck = bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} coordination {z_target} "
                     "connect yes", head=head).replace(
        "f_bc[1] f_bc[2]", "f_bc[1] f_bc[2] f_bc[3] f_bc[4] f_bc[5]")
    res = run_deck(tmp_path, deck, np_=np_, executable=exe)
    _, pairs_ = bond_set(tmp_path / "out.data", ordered=True)
    expect, njoin = connect_reference(ref, n, nb)
    # the same count (mean coordination), every atom bonded, one network,
    # exactly the reference set
    assert len(pairs_) == nb == len(expect)
    assert set(pairs_) == expect
    coord = np.bincount(np.array(pairs_).ravel(), minlength=n + 1)[1:]
    assert coord.min() >= 1 and parts(pairs_, n) == 1
    assert njoin >= isolated
    m = re.search(r"connect yes: (\d+) bonds of the spanning tree were not among the "
                  r"smallest gaps .* alone: (\d+) atoms without a bond, (\d+) connected parts",
                  res.output)
    assert m and (int(m.group(1)), int(m.group(2)), int(m.group(3))) == \
        (njoin, isolated, parts(greedy, n))
    assert f"bonded network: 1 connected part, all {n} atoms" in res.output
    th = res.thermo()
    assert th["bc[1]"][-1] == nb and th["bc[3]"][-1] == coord.max()
    assert th["bc[4]"][-1] == njoin and th["bc[5]"][-1] == 1


def test_without_connect_the_report_counts_the_parts(exe, tmp_path):
    x, r, box, _ = loose_sample()
    n, nb = len(x), math.ceil(4.0 * len(x) / 2)
    ref = reference_pairs(x, r, GMIN, GMAX)
    greedy = {(a, b) for _, a, b in ref[:nb]}
    write_sample(tmp_path / "s.data", x, r, box)
    deck = bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} coordination 4").replace(
        "f_bc[1] f_bc[2]", "f_bc[1] f_bc[2] f_bc[3] f_bc[4] f_bc[5]")
    res = run_deck(tmp_path, deck, executable=exe)
    _, pairs_ = bond_set(tmp_path / "out.data", ordered=True)
    assert set(pairs_) == greedy
    k = parts(greedy, n)
    assert f"bonded network: {k} connected parts" in res.output
    th = res.thermo()
    assert th["bc[4]"][-1] == 0 and th["bc[5]"][-1] == k


def test_connect_counts_existing_bonds(exe, tmp_path):
    """Bonds from the data file join parts too: a pair bonded in the data
    file needs no tree bond of this fix."""
    x, r, box, shrunk = loose_sample()
    n, nb = len(x), math.ceil(4.0 * len(x) / 2)
    ref = reference_pairs(x, r, GMIN, GMAX)
    # the closest pair of the first shrunk atom, given in the data file
    g, a, b = next(p for p in ref if shrunk[0] + 1 in p[1:])
    write_data(tmp_path / "s.data", DataFile(x, 2 * r, 8930.0, [(a - 1, b - 1)], box=box,
               extra_bonds_per_atom=14))
    res = run_deck(tmp_path, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} "
                                       "coordination 4 connect yes"), executable=exe)
    _, pairs_ = bond_set(tmp_path / "out.data")
    assert parts(pairs_, n) == 1 and len(pairs_) == nb + 1
    assert f"bonded network: 1 connected part, all {n} atoms" in res.output


def test_connect_error_when_the_window_cannot_connect(exe, tmp_path):
    x, r, box = fcc(n=(2, 2, 4))
    x = np.vstack([x, x.max(0) + [0, 0, 2.5 * R0]])      # one atom 5 um beyond the rest
    r = np.append(r, 0.5 * R0)
    box = [(lo, max(hi, x[:, k].max() + 3 * R0)) for k, (lo, hi) in enumerate(box)]
    res = expect_error(exe, tmp_path, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} "
                                                "coordination 3 connect yes"),
                       "'connect yes': the pairs with a surface gap in [-1e-06, 4e-06] "
                       "do not connect the 65 atoms", sample=(x, r, box))
    m = re.search(r"form (\d+) separate parts \(the largest with (\d+) atoms\), (\d+) atoms "
                  r"have no partner in the window; raise GMAX", res.output)
    assert m and (int(m.group(1)), int(m.group(2)), int(m.group(3))) == (2, len(x) - 1, 1)


# ---------------------------------------------------------------------------
# the created bonds carry load


@pytest.mark.parametrize("separate_run", [False, True])
def test_created_bond_has_the_stiffness_of_the_bond_style(exe, tmp_path, separate_run):
    """A pair bonded by the fix, then stretched at a prescribed rate: L/L0 and
    F_n = E A (L - L0)/L0 at step n, L0 of the bonded configuration (surface
    length), so k_n = E A / L0. Bonded in the setup of the loading run, or in
    a 'run 0' before it."""
    R, LC, v, nsteps = 15e-6, 40e-6, 0.05, 1000
    RB = 10e-6
    A = math.pi * RB ** 2
    L0 = LC - 2 * math.sqrt(R ** 2 - RB ** 2)
    write_data(tmp_path / "pair.data", DataFile([(LC / 2, 0, 0), (-LC / 2, 0, 0)], 2 * R, 8930.0,
               [], box=((-2e-4, 2e-4),) * 3, n_bond_types=1, extra_bonds_per_atom=1))
    first = "run 0\n" if separate_run else ""
    deck = deck_head("pair.data") + f"""
bond_style      musen/elastic
bond_coeff      1 {E} {NU} 150e6 150e6 {2 * RB}
pair_style      none
fix             bc all bond/create/musen btype 1 gap 0 2e-5
fix             integ all nve/sphere
timestep        1e-9
{first}group           a1 id 1
group           a2 id 2
fix             m1 a1 move linear {v} 0 0
fix             m2 a2 move linear {-v} 0 0
compute         bl all bond/musen/local
dump            dl all local {nsteps} bonds.dump c_bl[1] c_bl[2] c_bl[3] c_bl[4] c_bl[5]
dump_modify     dl format "%g %g %g %.15g %.15g"
run             {nsteps}
"""
    res = run_deck(tmp_path, deck, executable=exe)
    assert report(res.output)[:2] == (1, 2)
    lines = (tmp_path / "bonds.dump").read_text().splitlines()
    k = max(i for i, l in enumerate(lines) if l.startswith("ITEM: TIMESTEP"))
    row = [float(t) for t in lines[k + 9].split()]
    strain = 2 * v * nsteps * 1e-9 / L0
    kn = E * A / L0
    assert row[0:3] == [2, 1, 1] or row[0:3] == [1, 2, 1]
    assert abs(row[3] - (1 + strain)) < 1e-9
    assert abs(row[4] - kn * strain * L0) < 1e-9 * kn * strain * L0


def test_bonded_lattice_carries_tension(exe, tmp_path):
    """A bonded lattice pulled apart at the ends: the bond forces hold it
    together (the ends keep their distance change) and store energy."""
    x, r, box = fcc(n=(2, 2, 8))
    write_sample(tmp_path / "s.data", x, r, box)
    zlo, zhi = x[:, 2].min(), x[:, 2].max()
    deck = deck_head("s.data", cutoff=6e-5, skin=2e-6) + f"""
bond_style      musen/elastic
bond_coeff      {COEFF}
pair_style      none
fix             bc all bond/create/musen btype 1 gap {GMIN} {GMAX} coordination 6
region          bot block INF INF INF INF INF {zlo + 1e-6} units box
region          top block INF INF INF INF {zhi - 1e-6} INF units box
group           bot region bot
group           top region top
group           free subtract all bot top
fix             m1 bot move linear 0 0 0
fix             m2 top move linear 0 0 0.05
fix             integ free nve/sphere
timestep        1e-9
compute         b all bond/musen
compute         ztop top reduce ave z
compute         zfree free reduce max z
thermo_style    custom step c_b[1] c_b[2] c_b[3] c_zfree
thermo          500
run             2000
"""
    th = run_deck(tmp_path, deck, executable=exe).thermo()
    assert th["b[2]"][-1] == 0 and th["b[1]"][-1] == math.ceil(3 * len(x))
    assert th["b[3]"][0] == 0 and th["b[3]"][-1] > 0
    # the free particles followed the pulled end (they are bonded to it)
    assert th["zfree"][-1] > x[:, 2].max() - 2 * R0


# ---------------------------------------------------------------------------
# diameter rules


def test_diameter_min_sets_the_bond_coefficient(exe, tmp_path):
    x, r, box = fcc(n=(2, 2, 2))
    write_sample(tmp_path / "s.data", x, r, box)
    run_deck(tmp_path, bond_deck("s.data", f"btype 1 gap {GMIN} {GMAX} coordination 4 "
                                 "diameter min 12e-6"), executable=exe)
    text = (tmp_path / "out.data").read_text()
    coeffs = text.split("Bond Coeffs")[1].strip().splitlines()[0].split()
    assert float(coeffs[5]) == 12e-6 and float(coeffs[1]) == E


def test_diameter_ratio_one_type_per_size(exe, tmp_path):
    x, _, box = fcc(n=(2, 2, 4), rel_spread=0.0)
    r = np.where(np.arange(len(x)) % 3 == 0, 0.8 * R0, R0)
    write_sample(tmp_path / "s.data", x, r, box, n_bond_types=2)
    coeff = f"* {E} {NU} 150e6 150e6 {DB}"
    run_deck(tmp_path, bond_deck("s.data", f"btype 1 gap -3e-6 {GMAX} coordination 5 "
                                 "diameter ratio 1.5", coeff=coeff), executable=exe)
    text = (tmp_path / "out.data").read_text()
    rows = text.split("Bond Coeffs")[1].strip().splitlines()[:2]
    db = {int(l.split()[0]): float(l.split()[5]) for l in rows}
    assert db == {1: pytest.approx(1.5 * 0.8 * R0, rel=1e-5), 2: pytest.approx(1.5 * R0, rel=1e-5)}
    d = read_data(tmp_path / "out.data")
    rmin = np.minimum(d["radii"][d["bonds"][:, 0]], d["radii"][d["bonds"][:, 1]])
    expect = np.where(np.isclose(rmin, 0.8 * R0), 1, 2)
    assert set(d["bond_types"]) == {1, 2} and np.all(d["bond_types"] == expect)


# ---------------------------------------------------------------------------
# bad input


def expect_error(exe, tmp_path, deck, message, extra=14, n_bond_types=1, sample=None):
    x, r, box = sample or fcc(n=(2, 2, 4))
    write_sample(tmp_path / "s.data", x, r, box, extra=extra, n_bond_types=n_bond_types)
    res = run_deck(tmp_path, deck, check=False, executable=exe)
    assert "ERROR" in res.output, res.output[-2000:]
    assert message in res.output, res.output[-2000:]
    return res


GOOD = f"btype 1 gap {GMIN} {GMAX} coordination 6"

BAD_ARGS = {
    "unreachable": (f"btype 1 gap 0 1e-7 coordination 6",
                    "target coordination 6 is not reachable"),
    "unknown_keyword": (f"{GOOD} seed 5", "unknown keyword 'seed'"),
    "gmin_above_gmax": ("btype 1 gap 2e-6 1e-6", "GMIN = 2e-06 is larger than GMAX = 1e-06"),
    "btype_too_large": ("btype 2 gap 0 1e-6", "bond type 2 is out of range"),
    "btype_zero": ("btype 0 gap 0 1e-6", "bond type 0 is out of range"),
    "no_btype": ("gap 0 1e-6", "keyword 'btype T' is required"),
    "no_gap": ("btype 1 coordination 6", "keyword 'gap GMIN GMAX' is required"),
    "gap_one_value": ("btype 1 gap 1e-6", "'gap' needs two values"),
    "coordination_zero": (f"btype 1 gap {GMIN} {GMAX} coordination 0",
                          "'coordination' must be > 0"),
    "connect_value": (f"{GOOD} connect maybe", "'connect' must be followed by yes or no"),
    "connect_missing": (f"{GOOD} connect", "keyword 'connect' needs a value"),
    "diameter_word": (f"{GOOD} diameter max 1e-5", "'min D_b' or 'ratio R'"),
    "diameter_ratio_large": (f"{GOOD} diameter ratio 2.5", "needs 0 < R <= 2"),
    "diameter_ratio_types": (f"{GOOD} diameter ratio 1.0",
                             "needs one bond type per particle size"),
}


@pytest.mark.parametrize("case", list(BAD_ARGS))
def test_bad_arguments(exe, tmp_path, case):
    args, message = BAD_ARGS[case]
    expect_error(exe, tmp_path, bond_deck("s.data", args), message)


def test_unreachable_target_says_what_is_reachable(exe, tmp_path):
    res = expect_error(exe, tmp_path, bond_deck("s.data", "btype 1 gap 0 5e-7 coordination 8"),
                       "is not reachable")
    m = re.search(r"the window holds (\d+) pairs of the (\d+) atoms, i.e. a mean "
                  r"coordination of at most ([0-9.]+)", res.output)
    assert m and abs(float(m.group(3)) - 2 * int(m.group(1)) / int(m.group(2))) < 1e-4


@pytest.mark.parametrize("extra", [0, 2])
def test_no_free_bond_slots(exe, tmp_path, extra):
    res = expect_error(exe, tmp_path, bond_deck("s.data", GOOD), "no free bond slots",
                       extra=extra)
    assert "extra bond per atom" in res.output and "create_box" in res.output
    assert f", {extra} per atom are reserved" in res.output


def test_wrong_atom_style(exe, tmp_path):
    deck = """units si
atom_style      sphere
region          reg block 0 1e-4 0 1e-4 0 1e-4 units box
create_box      1 reg
fix             bc all bond/create/musen btype 1 gap 0 1e-6
"""
    expect_error(exe, tmp_path, deck, "requires an atom style with bonds")


def test_ghost_cutoff_too_short(exe, tmp_path):
    head = deck_head("s.data", cutoff=2e-5, skin=2e-6)   # < 2 r_max + GMAX = 24 um
    expect_error(exe, tmp_path, bond_deck("s.data", GOOD, head=head),
                 "ghost cutoff")


def test_newton_bond_off(exe, tmp_path):
    head = deck_head("s.data", cutoff=6e-5, skin=2e-6).replace("newton          off on",
                                                               "newton          off off")
    deck = bond_deck("s.data", GOOD, head=head, style="harmonic", coeff="1 100.0 2e-5")
    expect_error(exe, tmp_path, deck, "Fix bond/create/musen requires newton_bond on")


def test_diameter_needs_musen_bonds(exe, tmp_path):
    x, _, box = fcc(n=(2, 2, 2), rel_spread=0.0)
    deck = bond_deck("s.data", f"{GOOD} diameter min 1e-5", style="harmonic",
                     coeff="1 100.0 2e-5")
    expect_error(exe, tmp_path, deck, "'diameter' requires bond_style musen/elastic",
                 sample=(x, np.full(len(x), R0), box))


# ---------------------------------------------------------------------------
# the in-deck generation example, tiny beam


def test_in_deck_generation_of_a_tiny_beam(exe, tmp_path):
    deck = (ROOT / "examples" / "deck_generation" / "in.generate_beam").read_text()
    phi = 0.66
    beam = np.array([0.4e-3, 0.12e-3, 0.12e-3])      # about 360 particles
    head = (f"variable scale index 1\nvariable phi index {phi}\n"
            f"variable L index {beam[0]}\nvariable b index {beam[1]}\n"
            f"variable h index {beam[2]}\n")
    res = run_deck(tmp_path, head + deck, executable=exe, timeout=600)
    m = re.search(r"SUMMARY particles (\d+) fraction ([0-9.e-]+) target ([0-9.]+) bonds "
                  r"(\d+) coordination ([0-9.e-]+) kinetic_per_particle ([0-9.e+-]+)",
                  res.output)
    assert m, res.output[-3000:]
    n, frac, nb, z, ek = int(m.group(1)), float(m.group(2)), int(m.group(4)), \
        float(m.group(5)), float(m.group(6))
    print(f"tiny beam: {n} particles, fraction {frac:.5f} (target {phi}), "
          f"coordination {z:.4f}, kinetic energy per particle {ek:.2e} J")
    assert abs(frac - phi) <= 0.005
    assert abs(z - 6) <= 0.1 and ek < 1e-18
    d = read_data(tmp_path / "beam_deck.data")
    assert len(d["ids"]) == n and len(d["bonds"]) == nb
    # the copper fraction of the beam box from the data file itself
    vol = np.sum(4 / 3 * np.pi * d["radii"] ** 3)
    assert abs(vol / np.prod(beam) - phi) <= 0.005
    # all four size fractions are there
    sizes = np.unique(np.round(2 * d["radii"] * 1e6))
    assert list(sizes) == [20, 26, 32, 40]
    # compacted between flat walls on the four long faces (y = 0, b and
    # z = 0, h) and relaxed against them as rigid walls: every particle
    # inside them, so the section of the particles is the nominal b x h (a
    # particle pressed into a face would move the outer fibre out); the ends
    # (x) are cut, particles protrude there
    x, r = d["positions"], d["radii"]
    for axis in (1, 2):
        pen = np.r_[r - x[:, axis], x[:, axis] + r - beam[axis]]
        assert pen.max() <= 1e-9 * beam[axis], (axis, pen.max())
        extent = np.max(x[:, axis] + r) - np.min(x[:, axis] - r)
        assert extent == pytest.approx(beam[axis], rel=1e-6)
    assert np.min(x[:, 0] - r) < -0.5 * r.min() or np.max(x[:, 0] + r) > beam[0] + 0.5 * r.min()
    # bonds inside the gap window of the deck (-4 um .. 10 um), no duplicates,
    # every particle bonded into one network (connect yes)
    b = d["bonds"]
    gap = (np.linalg.norm(d["positions"][b[:, 0]] - d["positions"][b[:, 1]], axis=1)
           - d["radii"][b[:, 0]] - d["radii"][b[:, 1]])
    assert gap.min() >= -4e-6 and gap.max() <= 10e-6
    assert len({tuple(p) for p in np.sort(b, axis=1)}) == len(b)
    assert np.bincount(b.ravel(), minlength=n).min() >= 1
    assert "bonded network: 1 connected part" in res.output
