"""EXP.csv / CAMPAIGN.json validation: every malformed case names file, row and column. No simulation."""
import json

import pytest

from liggghts_bpm.gap import data
from liggghts_bpm.gap.data import InputError

HEADER = "cu_vol_frac,porosity,E_GPa,E_std_GPa,n"
GOOD_ROWS = ["0.62,0.05,4.0,0.2,3", "0.655,0.05,5.0,0.3,4", "0.69,0.05,7.0,0.4,5"]


def write(tmp_path, text, name="EXP.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def exp_file(tmp_path, header=HEADER, rows=GOOD_ROWS):
    return write(tmp_path, "\n".join([header] + list(rows)) + "\n")


def expect_error(fn, *args, file=None, row=None, column=None, words=()):
    with pytest.raises(InputError) as info:
        fn(*args)
    err = info.value
    if file is not None:
        assert err.file == str(file)
        assert str(file) in str(err)
    assert err.row == row, str(err)
    if row is not None:
        assert f"row {row}" in str(err)
    assert err.column == column, str(err)
    if column is not None:
        assert f"'{column}'" in str(err)
    for w in words:
        assert w in str(err), str(err)
    return err


def test_good_file_units_sorted_and_extra_columns_ignored(tmp_path):
    curve = write(tmp_path, "deflection_m,force_N\n0,0\n1e-6,0.1\n2e-6,0.2\n", "c62.csv")
    p = exp_file(tmp_path, HEADER + ",strength_MPa,strength_std_MPa,curve_file,operator",
                 ["0.69,0.05,7.0,0.4,5,60,3,,bob", f"0.62,0.05,4.0,0.2,3,50,2,{curve.name},ann",
                  "0.655,0.05,5.0,0.3,4,55,2.5,,eve"])
    e = data.read_experiment(p)
    assert e.cu == [0.62, 0.655, 0.69]
    c = e.compositions[0]
    assert c.E == pytest.approx(4e9) and c.E_std == pytest.approx(0.2e9) and c.n == 3
    assert c.strength == pytest.approx(50e6) and c.E_sem == pytest.approx(0.2e9 / 3 ** 0.5)
    assert c.curve.force == (0.0, 0.1, 0.2) and c.row == 3
    assert e.has_strength and e.has_curves
    assert len(e.warnings) == 1 and "'operator'" in e.warnings[0] and "not used" in e.warnings[0]


def test_zero_or_missing_std_with_several_specimens_is_an_error_or_a_stated_floor(tmp_path):
    """A zero standard deviation over n >= 2 specimens would make the band zero (a NaN deviance and a verdict from
    nothing): an error naming the row, or with std_floor the floor times the mean and a warning naming the row."""
    p = exp_file(tmp_path, rows=["0.62,0.05,4.0,0,3", "0.655,0.05,5.0,0.3,4", "0.69,0.05,7.0,0.4,5"])
    expect_error(data.read_experiment, p, file=p, row=2, column="E_std_GPa", words=("n = 3", "--std-floor"))
    p = exp_file(tmp_path, rows=["0.62,0.05,4.0,0.2,3", "0.655,0.05,5.0,,4", "0.69,0.05,7.0,0.4,5"])
    expect_error(data.read_experiment, p, file=p, row=3, column="E_std_GPa", words=("missing",))
    e = data.read_experiment(p, std_floor=0.03)
    c = e.compositions[1]
    assert c.E_std == pytest.approx(0.03 * 5e9) and "row 3" in e.warnings[0] and "0.03" in e.warnings[0]
    # one specimen: no standard deviation to give; the pooled scatter of the others stands in
    p = exp_file(tmp_path, rows=["0.62,0.05,4.0,,1", "0.655,0.05,5.0,0.3,4", "0.69,0.05,7.0,0.4,5"])
    assert data.read_experiment(p).compositions[0].E_std == 0.0
    p = exp_file(tmp_path, rows=["0.62,0.05,4.0,,1", "0.655,0.05,5.0,0,1", "0.69,0.05,7.0,,1"])
    expect_error(data.read_experiment, p, file=p, row=2, column="E_std_GPa", words=("no row",))
    p = exp_file(tmp_path, HEADER + ",strength_MPa,strength_std_MPa",
                 ["0.62,0.05,4.0,0.2,3,50,0", "0.655,0.05,5.0,0.3,4,55,2", "0.69,0.05,7.0,0.4,5,60,3"])
    expect_error(data.read_experiment, p, file=p, row=2, column="strength_std_MPa")


def test_strength_on_some_rows_only_is_an_error_naming_the_empty_rows(tmp_path):
    p = exp_file(tmp_path, HEADER + ",strength_MPa,strength_std_MPa",
                 ["0.62,0.05,4.0,0.2,3,,", "0.655,0.05,5.0,0.3,4,55,2", "0.69,0.05,7.0,0.4,5,,"])
    expect_error(data.read_experiment, p, file=p, row=2, column="strength_MPa", words=("row(s) 2, 4",))
    p = exp_file(tmp_path, HEADER + ",strength_MPa,strength_std_MPa",
                 ["0.62,0.05,4.0,0.2,3,,", "0.655,0.05,5.0,0.3,4,,", "0.69,0.05,7.0,0.4,5,,"])
    assert not data.read_experiment(p).has_strength       # an empty column: not measured


@pytest.mark.parametrize("missing", data.REQUIRED_COLUMNS)
def test_missing_required_column(tmp_path, missing):
    cols = HEADER.split(",")
    keep = [i for i, c in enumerate(cols) if c != missing]
    rows = [",".join(r.split(",")[i] for i in keep) for r in GOOD_ROWS]
    p = exp_file(tmp_path, ",".join(cols[i] for i in keep), rows)
    expect_error(data.read_experiment, p, file=p, row=1, column=missing, words=("missing",))


@pytest.mark.parametrize("col,value", [("cu_vol_frac", "abc"), ("E_GPa", "5,0x"), ("n", "three"),
                                        ("E_std_GPa", ""), ("porosity", "nan")])
def test_non_numeric_value(tmp_path, col, value):
    idx = HEADER.split(",").index(col)
    cells = GOOD_ROWS[1].split(",")
    cells[idx] = value if "," not in value else '"' + value + '"'
    p = exp_file(tmp_path, rows=[GOOD_ROWS[0], ",".join(cells), GOOD_ROWS[2]])
    expect_error(data.read_experiment, p, file=p, row=3, column=col)


@pytest.mark.parametrize("col,value", [("cu_vol_frac", "65.5"), ("cu_vol_frac", "0"), ("cu_vol_frac", "1"),
                                        ("porosity", "-0.01"), ("porosity", "1.2")])
def test_fraction_outside_unit_interval(tmp_path, col, value):
    idx = HEADER.split(",").index(col)
    cells = GOOD_ROWS[2].split(",")
    cells[idx] = value
    p = exp_file(tmp_path, rows=[GOOD_ROWS[0], GOOD_ROWS[1], ",".join(cells)])
    expect_error(data.read_experiment, p, file=p, row=4, column=col, words=("outside",))


@pytest.mark.parametrize("col,value", [("E_GPa", "-5"), ("E_GPa", "0"), ("E_std_GPa", "-0.1"),
                                        ("n", "0"), ("n", "2.5")])
def test_negative_modulus_std_or_bad_n(tmp_path, col, value):
    idx = HEADER.split(",").index(col)
    cells = GOOD_ROWS[0].split(",")
    cells[idx] = value
    p = exp_file(tmp_path, rows=[",".join(cells)] + GOOD_ROWS[1:])
    expect_error(data.read_experiment, p, file=p, row=2, column=col)


def test_negative_strength_std(tmp_path):
    p = exp_file(tmp_path, HEADER + ",strength_MPa,strength_std_MPa",
                 [r + ",50,2" for r in GOOD_ROWS[:2]] + [GOOD_ROWS[2] + ",50,-2"])
    expect_error(data.read_experiment, p, file=p, row=4, column="strength_std_MPa", words=("negative",))


def test_missing_curve_file(tmp_path):
    p = exp_file(tmp_path, HEADER + ",curve_file", [GOOD_ROWS[0] + ",", GOOD_ROWS[1] + ",nowhere.csv",
                                                    GOOD_ROWS[2] + ","])
    expect_error(data.read_experiment, p, file=p, row=3, column="curve_file", words=("nowhere.csv", "not found"))


def test_malformed_curve_file_names_the_curve(tmp_path):
    bad = write(tmp_path, "deflection_m,force_N\n0,0\n1e-6,x\n2e-6,0.2\n", "bad.csv")
    p = exp_file(tmp_path, HEADER + ",curve_file", [GOOD_ROWS[0] + ",bad.csv"] + GOOD_ROWS[1:])
    expect_error(data.read_experiment, p, file=bad, row=3, column="force_N")


def test_spreadsheet_exports_are_read_or_named(tmp_path):
    """What spreadsheets write: a UTF-8 byte-order mark and CRLF line ends are read as the plain file; a Latin-1
    byte is read with a warning naming the file (a CAMPAIGN.json with a mark too); semicolons as separators, and a
    row with more values than the header (a decimal comma), are errors naming the file and row."""
    plain = data.read_experiment(exp_file(tmp_path))
    text = "\r\n".join([HEADER] + GOOD_ROWS) + "\r\n"
    marked = tmp_path / "bom.csv"
    marked.write_bytes(b"\xef\xbb\xbf" + text.encode())
    e = data.read_experiment(marked)
    assert [c.E for c in e.compositions] == [c.E for c in plain.compositions] and not e.warnings
    latin = tmp_path / "latin.csv"
    latin.write_bytes(("\n".join([HEADER + ",note"] + [r + ",caf" for r in GOOD_ROWS]) + "\n").encode()
                      .replace(b"caf\n", b"caf\xe9\n", 1))
    e = data.read_experiment(latin)
    assert e.cu == plain.cu and any("Latin-1" in w and "row 2" in w for w in e.warnings), e.warnings
    c = tmp_path / "CAMPAIGN.json"
    c.write_bytes(b"\xef\xbb\xbf" + json.dumps({"seeds": [1, 2, 4]}).encode())
    assert data.read_campaign(c).seeds == (1, 2, 4)
    semi = exp_file(tmp_path, HEADER.replace(",", ";"), [r.replace(",", ";") for r in GOOD_ROWS])
    expect_error(data.read_experiment, semi, file=semi, row=1, words=("';'", "comma"))
    comma = exp_file(tmp_path, rows=[GOOD_ROWS[0], "0,655,0.05,5.0,0.3,4", GOOD_ROWS[2]])
    expect_error(data.read_experiment, comma, file=comma, row=3, words=("6 fields", "header has 5"))
    trailing = exp_file(tmp_path, rows=[r + ",," for r in GOOD_ROWS])      # empty cells past the header: fine
    assert data.read_experiment(trailing).cu == plain.cu
    bad_curve = tmp_path / "c.csv"
    bad_curve.write_bytes(b"deflection_m,force_N\n0,0\n1e-6,0.1\xe9\n2e-6,0.2\n")
    expect_error(data.read_curve, bad_curve, file=bad_curve, row=3, words=("UTF-8",))

def test_fewer_than_two_compositions(tmp_path):
    p = exp_file(tmp_path, rows=GOOD_ROWS[:1])
    expect_error(data.read_experiment, p, file=p, words=("fewer than two",))


def test_duplicate_composition(tmp_path):
    p = exp_file(tmp_path, rows=GOOD_ROWS + ["0.62,0.05,4.1,0.2,3"])
    expect_error(data.read_experiment, p, file=p, row=5, column="cu_vol_frac", words=("row 2",))


def test_calibration_composition_absent(tmp_path):
    p = exp_file(tmp_path, rows=[GOOD_ROWS[0], GOOD_ROWS[2]])
    c = write(tmp_path, json.dumps({"calibrate_at": [0.655]}), "CAMPAIGN.json")
    expect_error(data.load_inputs, p, c, file=p, column="cu_vol_frac", words=("0.655", "absent"))


def test_default_calibration_at_the_nearest_row(tmp_path):
    """Without calibrate_at and no row at Table 3's 0.655, the row nearest to it (at the base sample's porosity
    and the default set-up) is the calibration composition, with a warning naming it; given explicitly, an
    absent composition stays an error that lists the rows."""
    rows = ["0.60,0.05,3.0,0.2,3", "0.66,0.10,5.0,0.3,3", "0.665,0.05,5.1,0.3,3", "0.64,0.05,4.4,0.3,3",
            "0.71,0.05,7.0,0.4,3"]
    p = exp_file(tmp_path, rows=rows)
    experiment, spec, cal_rows = data.load_inputs(p, None)
    assert spec.calibrate_at == (0.665,)                 # 0.66 is nearer but at another porosity
    assert [experiment.compositions[i].cu_vol_frac for i in cal_rows] == [0.665]
    assert any("65.5" in w and "66.5" in w and "row 4" in w for w in experiment.warnings), experiment.warnings
    c = write(tmp_path, json.dumps({"calibrate_at": [0.655]}), "CAMPAIGN.json")
    expect_error(data.load_inputs, p, c, file=p, column="cu_vol_frac", words=("absent", "0.6, 0.64, 0.66, 0.665"))
    with_table3_row = exp_file(tmp_path, rows=rows + ["0.655,0.05,4.9,0.3,3"])
    experiment, spec, _ = data.load_inputs(with_table3_row, None)
    assert spec.calibrate_at == (0.655,) and not experiment.warnings


def test_campaign_defaults_from_inputs():
    spec = data.read_campaign(None)
    assert spec.calibrate_at == (0.655,)  # Table 3 calibration composition
    assert spec.calibrate == ("E_b",) and spec.seeds == (1, 2, 3)
    assert spec.base.name == "sample_65.5.json" and spec.base.is_file()


@pytest.mark.parametrize("raw,key", [({"seed": [1]}, "seed"), ({"calibrate": ["E_b", "nu_b"]}, "calibrate"),
                                     ({"calibrate": ["sigma_b"]}, "calibrate"), ({"scale": [1, 2]}, "scale"),
                                     ({"seeds": [1]}, "seeds"), ({"seeds": [1, 1]}, "seeds"),
                                     ({"calibrate_at": [65.5]}, "calibrate_at"), ({"base": "no/such.json"}, "base")])
def test_campaign_malformed(tmp_path, raw, key):
    c = write(tmp_path, json.dumps(raw), "CAMPAIGN.json")
    expect_error(data.read_campaign, c, file=c, column=key)


def test_campaign_not_json(tmp_path):
    c = write(tmp_path, '{"seeds": [1, 2,\n', "CAMPAIGN.json")
    err = expect_error(data.read_campaign, c, file=c, row=2)
    assert "JSON" in str(err)


def test_sigma_b_calibration_needs_strength(tmp_path):
    p = exp_file(tmp_path)
    c = write(tmp_path, json.dumps({"calibrate": ["E_b", "sigma_b"]}), "CAMPAIGN.json")
    expect_error(data.load_inputs, p, c, file=p, row=3, column="strength_MPa")


def test_benchmark_campaign_option_is_validated_before_any_twin(tmp_path):
    """`gap benchmark --campaign FILE`: a malformed campaign stops at once with exit code 2 and the key named,
    before a twin is made (nothing written under --out but the folder's absence)."""
    import subprocess
    from conftest import ROOT
    c = write(tmp_path, json.dumps({"calibrate": ["E_b"], "seed": [1, 2]}), "CAMPAIGN.json")
    out = tmp_path / "bench"
    p = subprocess.run([str(ROOT / "tools" / "bpm"), "gap", "benchmark", "--campaign", str(c), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert "'seed'" in p.stderr and str(c) in p.stderr
    assert not (out / "twins").exists()


def test_calibration_composition_leaves_room_for_the_reference_packing(tmp_path):
    """coordination's Z_c,cal takes beams at cu_cal + CAL_CONTACT_OFFSETS: a calibrate_at too near 0 or 1 is
    refused up front, naming the key, instead of failing inside a simulation on a composition nobody asked for."""
    from liggghts_bpm.gap import effects
    assert data.CAL_MARGIN == max(abs(d) for d in effects.CAL_CONTACT_OFFSETS)
    for bad in (0.995, 0.005):
        c = write(tmp_path, json.dumps({"calibrate_at": [bad]}), "CAMPAIGN.json")
        expect_error(data.read_campaign, c, file=c, column="calibrate_at", words=("0.01",))


def test_setup_columns_and_repeated_compositions(tmp_path):
    """span_mm, b_mm, h_mm, rate_mm_s per row (empty: Table 1's beam at 10 mm/s); a copper content may repeat at
    another porosity or in another test, never in the same one; the calibration row is the one in the default
    test at the base sample's porosity."""
    head = HEADER + ",span_mm,b_mm,h_mm,rate_mm_s"
    p = exp_file(tmp_path, head, ["0.62,0.05,4.0,0.2,3,,,,", "0.655,0.05,5.0,0.3,4,,,,", "0.655,0.12,4.5,0.3,4,,,,",
                                  "0.655,0.05,4.6,0.3,4,2.52,,,", "0.69,0.05,7.0,0.4,5,,,,1"])
    e = data.read_experiment(p)
    assert len(e.compositions) == 5
    by_row = {c.row: c for c in e.compositions}
    assert by_row[2].setup.is_default and by_row[2].setup.measurement() is None
    assert by_row[5].setup.span == pytest.approx(2.52e-3)
    assert by_row[5].setup.measurement() == pytest.approx(dict(span_factor=0.7, rate_factor=1.0, b_factor=1.0,
                                                               h_factor=1.0))
    assert by_row[6].setup.measurement()["rate_factor"] == pytest.approx(0.1)
    assert e.compositions[e.index_of(0.655, 0.05)].row == 3          # default test, base porosity
    c = write(tmp_path, "{}", "CAMPAIGN.json")
    _, _, cal = data.load_inputs(p, c)
    assert [e.compositions[i].row for i in cal] == [3]
    p = exp_file(tmp_path, head, ["0.62,0.05,4.0,0.2,3,,,,", "0.655,0.05,5.0,0.3,4,3.6,,,",
                                  "0.655,0.05,5.1,0.3,4,,,,"])
    expect_error(data.read_experiment, p, file=p, row=4, column="cu_vol_frac", words=("row 3", "same set-up"))
    p = exp_file(tmp_path, head, ["0.62,0.05,4.0,0.2,3,-1,,,", "0.655,0.05,5.0,0.3,4,,,,"])
    expect_error(data.read_experiment, p, file=p, row=2, column="span_mm", words=("positive",))


def test_a_test_the_simulator_cannot_run_is_named(tmp_path):
    """A span the simulated beam cannot hold: an input error naming the row and the column (exit code 2)."""
    from liggghts_bpm.gap import pipeline, simulate
    p = exp_file(tmp_path, HEADER + ",span_mm", ["0.62,0.05,4.0,0.2,3,", "0.655,0.05,5.0,0.3,4,9.0"])
    e = data.read_experiment(p)
    with pytest.raises(InputError) as info:
        pipeline.check_rows(e, simulate.simulate)
    assert info.value.row == 3 and info.value.column == "span_mm" and "span_factor" in str(info.value)
    # the beam holds the specimen's slenderness, not its span: Table 1's specimen scaled as a whole by 2 is run
    # (as Table 1's test), a specimen at a shorter span than that slenderness allows is refused
    p = exp_file(tmp_path, HEADER + ",span_mm,b_mm,h_mm", ["0.62,0.05,4.0,0.2,3,,,",
                                                           "0.655,0.05,5.0,0.3,4,7.2,0.512,0.47",
                                                           "0.69,0.05,6.0,0.3,4,1.5,,"])
    e = data.read_experiment(p)
    with pytest.raises(InputError) as info:
        pipeline.check_rows(e, simulate.simulate)
    assert info.value.row == 4 and "slenderness" in str(info.value)
    assert simulate.beam_span_factor(simulate.check_measurement(e.compositions[1].setup.measurement())) == \
        pytest.approx(1.0)


def test_rows_file_and_merge(tmp_path):
    rows = write(tmp_path, "cu_vol_frac,porosity,span_mm,n\n0.655,0.02,,5\n0.655,0.12,2.52,4\n", "rows.csv")
    r = data.read_rows(rows)
    assert r[0]["span_mm"] == pytest.approx(3.6) and r[1]["span_mm"] == pytest.approx(2.52) and r[1]["n"] == 4
    bad = write(tmp_path, "cu_vol_frac,porosity\n1.2,0.02\n", "bad.csv")
    expect_error(data.read_rows, bad, file=bad, row=2, column="cu_vol_frac")
    a = exp_file(tmp_path)
    (tmp_path / "sub").mkdir()
    curve = write(tmp_path / "sub", "deflection_m,force_N\n0,0\n1e-6,0.1\n2e-6,0.2\n", "c.csv")
    b = write(tmp_path / "sub", HEADER + ",span_mm,curve_file\n0.655,0.12,4.5,0.3,4,2.52," + curve.name + "\n",
              "EXP_b.csv")
    m = data.merge_experiments([a, b], tmp_path / "out" / "EXP.csv")
    assert len(m.compositions) == 4
    moved = next(c for c in m.compositions if c.curve is not None)
    assert moved.curve.path.resolve() == curve.resolve() and moved.setup.span == pytest.approx(2.52e-3)


def test_every_separating_measurement_is_a_row_the_simulator_runs(tmp_path):
    """Each effect's separating measurement, written as EXP.csv rows (inference.rows_for), is a test the
    simulator accepts; the size measurement (the specimen scaled as a whole) keeps Table 1's slenderness."""
    from liggghts_bpm.gap import effects, inference, simulate
    p = exp_file(tmp_path, HEADER, ["0.62,0.05,4.0,0.2,3", "0.655,0.05,5.0,0.3,4", "0.69,0.05,6,0.3,4"])
    e = data.read_experiment(p)
    for name, info in effects.INFO.items():
        for spec in info.separating_rows:
            for row in inference.rows_for(spec, e, [1]):
                meas = simulate.check_measurement(row["_setup"].measurement())
                if name == "size":
                    assert simulate.beam_span_factor(meas) == pytest.approx(1.0) and meas["h_factor"] == 2.0
