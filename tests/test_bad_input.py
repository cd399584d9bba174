"""Bad input gets a clear LIGGGHTS error that names the problem."""
import pytest

from conftest import deck_head, run_deck
from liggghts_bpm.io import DataFile, write_data

GOOD_COEFF = "1 6e9 0.3 150e6 150e6 20e-6"


def pair_data(path, distance=40e-6, radius=15e-6):
    write_data(path, DataFile(positions=[(distance / 2, 0, 0), (-distance / 2, 0, 0)],
               diameters=2 * radius, densities=8930.0, bonds=[(0, 1)],
               box=((-1e-4, 1e-4),) * 3))


def deck(style="musen/elastic", coeff=GOOD_COEFF, head=None, extra=""):
    return (head or deck_head("pair.data")) + f"""
bond_style      {style}
bond_coeff      {coeff}
pair_style      none
{extra}
fix             integ all nve/sphere
timestep        1e-9
run             10
"""


def expect_error(tmp_path, text, message, **data_kw):
    pair_data(tmp_path / "pair.data", **data_kw)
    res = run_deck(tmp_path, text, check=False)
    assert "ERROR" in res.output, res.output[-2000:]
    assert message in res.output, res.output[-2000:]
    assert "nan" not in res.output.lower().split("error")[0][-500:]


CASES = {
    "E_zero": (dict(coeff="1 0 0.3 150e6 150e6 20e-6"), "E_b must be > 0"),
    "E_negative": (dict(coeff="1 -6e9 0.3 150e6 150e6 20e-6"), "E_b must be > 0"),
    "nu_half": (dict(coeff="1 6e9 0.5 150e6 150e6 20e-6"), "nu_b must lie in (-1, 0.5)"),
    "nu_minus_one": (dict(coeff="1 6e9 -1 150e6 150e6 20e-6"), "nu_b must lie in (-1, 0.5)"),
    "sigma_n_zero": (dict(coeff="1 6e9 0.3 0 150e6 20e-6"), "sigma_n must be > 0"),
    "sigma_t_negative": (dict(coeff="1 6e9 0.3 150e6 -1 20e-6"), "sigma_t must be > 0"),
    "diameter_zero": (dict(coeff="1 6e9 0.3 150e6 150e6 0"), "bond diameter D_b must be > 0"),
    "coeff_count": (dict(coeff="1 6e9 0.3 150e6 150e6"), "needs 6 values"),
    "unknown_keyword": (dict(style="musen/elastic stiffness 3"),
                        "unknown keyword 'stiffness'"),
    "keyword_without_value": (dict(style="musen/elastic length"),
                              "keyword 'length' needs a value"),
    "bad_length_value": (dict(style="musen/elastic length middle"),
                         "'length' must be 'surface' or 'center'"),
    "bad_rotation_value": (dict(style="musen/elastic rotation lagrange"),
                           "'rotation' must be 'objective' or 'musen'"),
    "negative_damping": (dict(style="musen/elastic damping -0.1"), "'damping' must be >= 0"),
    "bad_break_value": (dict(style="musen/elastic break maybe"),
                        "'break' must be 'yes' or 'no'"),
    "break_without_value": (dict(style="musen/elastic break"), "keyword 'break' needs a value"),
    "unknown_musen_style": (dict(style="musen/plastic"), "Invalid bond style 'musen/plastic'"),
    "diameter_larger_than_both": (dict(coeff="1 6e9 0.3 150e6 150e6 40e-6"),
                                  "larger than both particles"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_parameters(driver, tmp_path, case):
    kw, message = CASES[case]
    expect_error(tmp_path, deck(**kw), message)


# bond_coeff of every musen style: the shared checks name the style in use,
# each law's own coefficients are checked with the value found
ELASTIC5 = "6e9 0.3 150e6 150e6 20e-6"
STYLE_COEFF_CASES = {
    "kelvin_td_negative": ("musen/kelvin", f"1 {ELASTIC5} -1e-8",
                           "Bond coeff musen/kelvin: retardation time t_d must be >= 0 (got -1e-08)"),
    "kelvin_count": ("musen/kelvin", f"1 {ELASTIC5}",
                     "Bond coeff for musen/kelvin needs 7 values: N E_b nu_b sigma_n sigma_t D_b t_d"),
    "kelvin_E_zero": ("musen/kelvin", "1 0 0.3 150e6 150e6 20e-6 1e-8",
                      "Bond coeff musen/kelvin: E_b must be > 0"),
    "kelvin_diameter_zero": ("musen/kelvin", "1 6e9 0.3 150e6 150e6 0 1e-8",
                             "Bond coeff musen/kelvin: bond diameter D_b must be > 0"),
    "viscoelastic_nu": ("musen/viscoelastic", "1 6e9 0.5 150e6 150e6 20e-6 1e-7 0.5",
                        "Bond coeff musen/viscoelastic: nu_b must lie in (-1, 0.5)"),
    "viscoelastic_sigma_n": ("musen/viscoelastic", "1 6e9 0.3 0 150e6 20e-6 1e-7 0.5",
                             "Bond coeff musen/viscoelastic: sigma_n must be > 0"),
    "viscoelastic_sigma_t": ("musen/viscoelastic", "1 6e9 0.3 150e6 -2 20e-6 1e-7 0.5",
                             "Bond coeff musen/viscoelastic: sigma_t must be > 0"),
    "viscoelastic_tau_negative": ("musen/viscoelastic", f"1 {ELASTIC5} -1e-7 0.5",
                                  "relaxation time tau must be > 0 (got -1e-07)"),
    "viscoelastic_ratio_negative": ("musen/viscoelastic", f"1 {ELASTIC5} 1e-7 -0.1",
                                    "modulus ratio E_1/E_b must lie in [0, 1) (got -0.1"),
    "viscoelastic_count": ("musen/viscoelastic", f"1 {ELASTIC5} 1e-7 0.5 3",
                           "Bond coeff for musen/viscoelastic needs 8 values"),
    "elastic_too_many": ("musen/elastic", f"1 {ELASTIC5} 1e-8", "needs 6 values"),
    "elastic_nu_minus_one": ("musen/elastic", "1 6e9 -1.5 150e6 150e6 20e-6",
                             "Bond coeff musen/elastic: nu_b must lie in (-1, 0.5)"),
    "not_a_number": ("musen/elastic", "1 6e9 0.3 abc 150e6 20e-6",
                     "Expected floating point parameter"),
    "type_out_of_range": ("musen/elastic", f"2 {ELASTIC5}", "Numeric index is out of bounds"),
}


@pytest.mark.parametrize("case", list(STYLE_COEFF_CASES))
def test_bad_bond_coeff_of_each_style(driver, tmp_path, case):
    style, coeff, message = STYLE_COEFF_CASES[case]
    expect_error(tmp_path, deck(style=style, coeff=coeff), message)


@pytest.mark.parametrize("style, coeff", [("musen/elastic", f"1 {ELASTIC5}"),
                                          ("musen/kelvin", f"1 {ELASTIC5} 1e-8"),
                                          ("musen/viscoelastic", f"1 {ELASTIC5} 1e-7 0.5")])
def test_bond_type_without_coefficients(driver, tmp_path, style, coeff):
    """Two bond types, coefficients for type 1 only: the run does not start."""
    write_data(tmp_path / "pair.data", DataFile(positions=[(20e-6, 0, 0), (-20e-6, 0, 0)],
               diameters=30e-6, densities=8930.0, bonds=[(0, 1)], n_bond_types=2,
               box=((-1e-4, 1e-4),) * 3))
    res = run_deck(tmp_path, deck(style=style, coeff=coeff), check=False)
    assert "ERROR" in res.output and "All bond coeffs are not set" in res.output, \
        res.output[-2000:]


def test_overlapping_pair_has_no_surface_length(driver, tmp_path):
    # centers 20 um apart, r = 15 um, R_b = 10 um: L0 = 20 - 2*11.18 um < 0
    expect_error(tmp_path, deck(), "initial length", distance=20e-6)


def test_communication_cutoff_shorter_than_bond(driver, tmp_path):
    expect_error(tmp_path, deck(head=deck_head("pair.data", cutoff=3e-5)),
                 "communication cutoff")


def test_newton_bond_off(driver, tmp_path):
    head = deck_head("pair.data").replace("newton          off on", "newton off off")
    expect_error(tmp_path, deck(head=head), "requires newton_bond on")


def test_no_ghost_velocities(driver, tmp_path):
    head = deck_head("pair.data").replace(" vel yes", " vel no")
    expect_error(tmp_path, deck(head=head), "communicate single vel yes")


def test_wrong_atom_style(driver, tmp_path):
    (tmp_path / "pair.data").write_text("""bond atoms

2 atoms
1 bonds
1 atom types
1 bond types

-1e-4 1e-4 xlo xhi
-1e-4 1e-4 ylo yhi
-1e-4 1e-4 zlo zhi

Masses

1 1e-10

Atoms

1 1 1 2e-5 0 0
2 1 1 -2e-5 0 0

Bonds

1 1 1 2
""")
    head = deck_head("pair.data").replace("hybrid sphere molecular", "molecular")
    text = deck(head=head).replace("fix             integ all nve/sphere",
                                   "fix             integ all nve")
    res = run_deck(tmp_path, text, check=False)
    assert "requires atom_style hybrid sphere molecular" in res.output, res.output[-2000:]


def test_center_length_accepts_wide_bond(driver, tmp_path):
    """Counter-check: the same wide bond is fine with 'length center'."""
    pair_data(tmp_path / "pair.data")
    run_deck(tmp_path, deck(style="musen/elastic length center",
                            coeff="1 6e9 0.3 150e6 150e6 40e-6"))


@pytest.mark.parametrize("extra,message", [
    ("fix keep all restart/forces\nfix visc all viscous 1e-6",
     "fix visc (viscous) adds forces and is defined after it"),
    ("fix keep all restart/forces now", "Fix restart/forces takes no arguments"),
    ("group one id 1\nfix keep one restart/forces", "must be applied to group all"),
])
def test_restart_forces_misuse(driver, tmp_path, extra, message):
    expect_error(tmp_path, deck(extra=extra), message)
