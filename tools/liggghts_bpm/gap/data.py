"""Reading and validating the gap-diagnosis inputs: EXP.csv (+ curve files) and CAMPAIGN.json.

Every problem raises `InputError`, whose message names the file, the row (line number in the file, the header
being line 1) and the column or key. The command line turns it into exit code 2.

EXP.csv columns (header row, one row per composition):
    required  cu_vol_frac, porosity (fractions, 0.655 not 65.5), E_GPa, E_std_GPa, n (specimens)
    optional  strength_MPa, strength_std_MPa (on every row or on none), curve_file (path relative to the
              CSV's folder; CSV with columns deflection_m, force_N: load-point travel relative to the supports)
    other columns are named in a warning and not used. Comma-separated, UTF-8 (a byte-order mark allowed;
    other bytes read as Latin-1 with a warning); a row with more values than the header is an error.

CAMPAIGN.json keys (all optional; unknown keys are an error). Defaults come from inputs/:
    calibrate_at  [0.655]   inputs/table3_bonds.json: bonds.calibrated_at_copper_vol_fraction (Table 3)
    calibrate     ["E_b"]   or ["E_b", "sigma_b"] (sigma_b also calibrates the strength level)
    scale         the simulator's default beam scale (simulate.Campaign's default, documented there)
    seeds         [1, 2, 3] packing seeds (at least two: their scatter is part of the uncertainty band)
    base          inputs/sample_<calibrate_at>.json: the Table 4 sample at the calibration composition
                  (relative paths: beside CAMPAIGN.json first, then the repository root)
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

from .backend import INPUTS, REPO_ROOT, TABLE1


REQUIRED_COLUMNS = ("cu_vol_frac", "porosity", "E_GPa", "E_std_GPa", "n")
SETUP_COLUMNS = ("span_mm", "b_mm", "h_mm", "rate_mm_s")   # the row's test: specimen and loading speed
OPTIONAL_COLUMNS = ("strength_MPa", "strength_std_MPa", "curve_file") + SETUP_COLUMNS
CURVE_COLUMNS = ("deflection_m", "force_N")
CAMPAIGN_KEYS = ("calibrate_at", "calibrate", "scale", "seeds", "base")
CAL_MARGIN = 0.01   # = max |effects.CAL_CONTACT_OFFSETS| (tests/test_gap_data.py checks the two agree)
CALIBRATABLE = ("E_b", "sigma_b")
COMPOSITION_TOL = 1e-4  # two fractions closer than this are the same composition


class InputError(ValueError):
    """A malformed input file; str() names file, row and column."""

    def __init__(self, file, problem, row=None, column=None):
        self.file, self.row, self.column, self.problem = str(file), row, column, problem
        where = [self.file]
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column '{column}'")
        super().__init__(": ".join([", ".join(where), problem]))


@dataclass(frozen=True)
class Curve:
    path: Path
    deflection: tuple  # m, load-point travel relative to the supports
    force: tuple       # N


@dataclass(frozen=True)
class Setup:
    """A row's test: the specimen's support span, width and height [m] and the crosshead speed [m/s]; the
    default is the seed paper's Table 1 beam at 10 mm/s."""
    span: float = TABLE1.support_span
    b: float = TABLE1.width
    h: float = TABLE1.height
    rate: float = TABLE1.upper_roller_velocity

    def __post_init__(self):
        # 12 significant digits: 3.6 mm read as 3.6e-3 m is Table 1's span, not 3.6000000000000003e-3
        for key in ("span", "b", "h", "rate"):
            object.__setattr__(self, key, float(f"{float(getattr(self, key)):.12g}"))

    @property
    def is_default(self):
        return self == Setup()

    def measurement(self):
        """The simulator's description of this test relative to Table 1 (simulate.check_measurement); None for
        the default test."""
        if self.is_default:
            return None
        d = Setup()
        return dict(span_factor=self.span / d.span, rate_factor=self.rate / d.rate, b_factor=self.b / d.b,
                    h_factor=self.h / d.h)

    def columns(self):
        return dict(span_mm=self.span * 1e3, b_mm=self.b * 1e3, h_mm=self.h * 1e3, rate_mm_s=self.rate * 1e3)

    def describe(self):
        d, parts = Setup(), []
        for key, unit, scale in (("span", "mm", 1e3), ("b", "mm", 1e3), ("h", "mm", 1e3), ("rate", "mm/s", 1e3)):
            if getattr(self, key) != getattr(d, key):
                parts.append(f"{key} {getattr(self, key) * scale:.4g} {unit}")
        return ", ".join(parts)


@dataclass(frozen=True)
class Composition:
    """One row of EXP.csv: a copper content and porosity tested in one set-up (rows may repeat a copper content
    at another porosity or in another set-up)."""
    row: int                    # line number in EXP.csv
    cu_vol_frac: float
    porosity: float
    E: float                    # Pa (mean over specimens)
    E_std: float                # Pa (specimen standard deviation)
    n: int                      # specimens
    strength: float | None = None      # Pa
    strength_std: float | None = None  # Pa
    curve: Curve | None = None
    setup: Setup = field(default_factory=Setup)

    @property
    def label(self):
        extra = self.setup.describe()
        return f"{100 * self.cu_vol_frac:.1f} % Cu, porosity {100 * self.porosity:.1f} %" + (
            f", {extra}" if extra else "")

    @property
    def E_sem(self):
        """Standard error of the measured mean modulus."""
        return self.E_std / math.sqrt(self.n)


@dataclass(frozen=True)
class Experiment:
    path: Path
    compositions: tuple  # of Composition, sorted by cu_vol_frac
    warnings: tuple = ()  # what was read but not used, or replaced (unknown columns, a standard-deviation floor)

    @property
    def cu(self):
        return [c.cu_vol_frac for c in self.compositions]

    @property
    def has_strength(self):
        return all(c.strength is not None and c.strength_std is not None for c in self.compositions)

    @property
    def has_curves(self):
        return any(c.curve is not None for c in self.compositions)

    def index_of(self, cu_vol_frac, porosity=None):
        """The row at this copper content tested in the default set-up (of several porosities the one nearest
        `porosity`); else the first row at it; None if there is none."""
        rows = [i for i, c in enumerate(self.compositions) if abs(c.cu_vol_frac - cu_vol_frac) <= COMPOSITION_TOL]
        if not rows:
            return None
        default = [i for i in rows if self.compositions[i].setup.is_default] or rows
        if porosity is None:
            return default[0]
        return min(default, key=lambda i: abs(self.compositions[i].porosity - porosity))


@dataclass(frozen=True)
class CampaignSpec:
    """CAMPAIGN.json after validation and defaults; `to_simulator()` gives simulate.Campaign."""
    path: Path | None
    calibrate_at: tuple = (0.655,)
    calibrate: tuple = ("E_b",)
    scale: tuple | None = None   # None = the simulator's default
    seeds: tuple = (1, 2, 3)
    base: Path = field(default_factory=lambda: INPUTS / "sample_65.5.json")
    calibrate_at_given: bool = True   # False: Table 3's calibration composition by default

    def to_simulator(self):
        from . import simulate
        kwargs = dict(calibrate_at=list(self.calibrate_at), calibrate=list(self.calibrate),
                      seeds=list(self.seeds), base=str(self.base))
        if self.scale is not None:
            kwargs["scale"] = tuple(self.scale)
        return simulate.Campaign(**kwargs)

    def as_json(self):
        return {"calibrate_at": list(self.calibrate_at), "calibrate": list(self.calibrate),
                "scale": None if self.scale is None else list(self.scale), "seeds": list(self.seeds),
                "base": str(self.base)}


# ------------------------------------------------------------------------------------------------ EXP.csv
def _number(text, file, row, column):
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(file, f"'{text}' is not a number", row, column) from None
    if not math.isfinite(value):
        raise InputError(file, f"'{text}' is not a finite number", row, column)
    return value


SEPARATORS = {";": "';'", "\t": "tabs"}


def _csv_lines(path, warnings=None):
    """The rows (lists of cells) of a CSV file. UTF-8 with or without a byte-order mark (Excel's "CSV UTF-8");
    other bytes: Latin-1 with a warning when `warnings` (a list) is given, else an error naming the file. A
    header of one cell holding ';' or tabs is an error that says so (comma-separated files only); a data row
    with more non-empty cells than the header is an error naming the row (a decimal comma splits a number)."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        row = raw[:err.start].count(b"\n") + 1
        if warnings is None:
            raise InputError(path, f"not UTF-8 text (byte 0x{raw[err.start]:02x}): save it as UTF-8", row) from None
        warnings.append(f"{path}: not UTF-8 (byte 0x{raw[err.start]:02x} in row {row}): read as Latin-1")
        text = raw.decode("latin-1")
    lines = list(csv.reader(io.StringIO(text, newline="")))
    if lines and len(lines[0]) == 1:
        sep = next((name for ch, name in SEPARATORS.items() if ch in lines[0][0]), None)
        if sep:
            raise InputError(path, f"the fields are separated by {sep}, not commas: save the file as "
                                   "comma-separated values (decimals with a point)", 1)
    width = len(lines[0]) if lines else 0
    for line_no, cells in enumerate(lines[1:], start=2):
        extra = [c for c in cells[width:] if c.strip()]
        if extra:
            raise InputError(path, f"{len(cells)} fields where the header has {width} (a decimal comma, or a "
                                   "value without its column?)", line_no)
    return lines


def _optional_number(text, file, row, column):
    return None if text is None or text.strip() == "" else _number(text, file, row, column)


def read_curve(path, csv_file=None, csv_row=None):
    """Read a force-deflection curve file (CSV deflection_m,force_N); errors name the curve file and row."""
    path = Path(path)
    if not path.is_file():
        raise InputError(csv_file or path, f"curve file '{path}' not found", csv_row, "curve_file")
    reader = iter(_csv_lines(path))
    header = next(reader, None)
    if header is None:
        raise InputError(path, "empty curve file", 1)
    header = [h.strip() for h in header]
    for col in CURVE_COLUMNS:
        if col not in header:
            raise InputError(path, f"missing column (need {', '.join(CURVE_COLUMNS)})", 1, col)
    idx = [header.index(c) for c in CURVE_COLUMNS]
    deflection, force = [], []
    for line_no, cells in enumerate(reader, start=2):
        if not cells or all(c.strip() == "" for c in cells):
            continue
        vals = []
        for col, i in zip(CURVE_COLUMNS, idx):
            vals.append(_number(cells[i] if i < len(cells) else "", path, line_no, col))
        deflection.append(vals[0])
        force.append(vals[1])
    if len(deflection) < 3:
        raise InputError(path, "a curve needs at least three points", None, None)
    return Curve(path=path, deflection=tuple(deflection), force=tuple(force))


def _data_rows(reader, pos):
    """(line number, cell(column) -> stripped text or None) of every non-blank data row of a CSV reader whose
    header gave the column positions `pos`."""
    for line_no, cells in enumerate(reader, start=2):
        if not cells or all(c.strip() == "" for c in cells):
            continue

        def cell(col, cells=cells):
            i = pos.get(col)
            return None if i is None or i >= len(cells) else cells[i].strip()
        yield line_no, cell


def read_experiment(path, std_floor=None, min_rows=2):
    """Read and validate EXP.csv; returns an Experiment sorted by copper content.

    A standard deviation of 0 (or an empty cell) where n >= 2 specimens were tested is an error naming the row:
    it would make the band zero. std_floor (a relative standard deviation, e.g. 0.02) replaces such values by
    std_floor x the mean instead, with a warning naming the rows. With n = 1 an empty or zero standard deviation
    means "unknown": the pooled scatter of the other compositions stands in for it."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file not found")
    warnings = []
    reader = iter(_csv_lines(path, warnings))
    header = next(reader, None)
    if header is None or all(h.strip() == "" for h in header):
        raise InputError(path, "empty file (need a header row)", 1)
    header = [h.strip() for h in header]
    for col in REQUIRED_COLUMNS:
        if col not in header:
            raise InputError(path, "missing required column", 1, col)
    has_strength = "strength_MPa" in header
    if has_strength != ("strength_std_MPa" in header):
        missing = "strength_std_MPa" if has_strength else "strength_MPa"
        raise InputError(path, "strength_MPa and strength_std_MPa go together", 1, missing)
    pos = {h: i for i, h in enumerate(header)}
    unknown = [h for h in header if h and h not in REQUIRED_COLUMNS + OPTIONAL_COLUMNS]
    if unknown:
        warnings.append(f"{path}: column(s) {', '.join(repr(u) for u in unknown)} not used by the diagnosis "
                        f"(known: {', '.join(REQUIRED_COLUMNS + OPTIONAL_COLUMNS)})")
    floored = []
    rows = []
    for line_no, cell in _data_rows(reader, pos):
        values = {col: _number(cell(col) if cell(col) is not None else "", path, line_no, col)
                  for col in REQUIRED_COLUMNS if col != "E_std_GPa"}
        values["E_std_GPa"] = _optional_number(cell("E_std_GPa"), path, line_no, "E_std_GPa")
        cu, por = values["cu_vol_frac"], values["porosity"]
        if not 0.0 < cu < 1.0:
            raise InputError(path, f"fraction {cu:g} outside (0, 1) (write 0.655, not 65.5)", line_no,
                             "cu_vol_frac")
        if not 0.0 <= por < 1.0:
            raise InputError(path, f"fraction {por:g} outside [0, 1)", line_no, "porosity")
        if cu + por >= 1.0:
            raise InputError(path, f"cu_vol_frac + porosity = {cu + por:g} leaves no polymer", line_no,
                             "porosity")
        if values["E_GPa"] <= 0.0:
            raise InputError(path, f"modulus {values['E_GPa']:g} GPa must be positive", line_no, "E_GPa")
        n = values["n"]
        if n < 1 or n != int(n):
            raise InputError(path, f"n = {cell('n')} must be a positive whole number of specimens",
                             line_no, "n")
        if values["E_std_GPa"] is not None and values["E_std_GPa"] < 0.0:
            raise InputError(path, f"standard deviation {values['E_std_GPa']:g} is negative", line_no,
                             "E_std_GPa")
        values["E_std_GPa"] = _checked_std(values["E_std_GPa"], values["E_GPa"], int(n), std_floor, path,
                                           line_no, "E_std_GPa", floored)
        strength = strength_std = None
        if has_strength:
            strength = _optional_number(cell("strength_MPa"), path, line_no, "strength_MPa")
            strength_std = _optional_number(cell("strength_std_MPa"), path, line_no, "strength_std_MPa")
            if (strength is None) != (strength_std is None):
                col = "strength_std_MPa" if strength_std is None else "strength_MPa"
                raise InputError(path, "strength and its standard deviation go together", line_no, col)
            if strength is not None and strength <= 0.0:
                raise InputError(path, f"strength {strength:g} MPa must be positive", line_no,
                                 "strength_MPa")
            if strength_std is not None and strength_std < 0.0:
                raise InputError(path, f"standard deviation {strength_std:g} is negative", line_no,
                                 "strength_std_MPa")
            if strength is not None:
                strength_std = _checked_std(strength_std, strength, int(n), std_floor, path, line_no,
                                            "strength_std_MPa", floored)
        setup = _read_setup(cell, path, line_no)
        curve = None
        curve_name = cell("curve_file")
        if curve_name:
            curve_path = Path(curve_name)
            if not curve_path.is_absolute():
                curve_path = path.parent / curve_path
            curve = read_curve(curve_path, path, line_no)
        rows.append(Composition(
            row=line_no, cu_vol_frac=cu, porosity=por, E=values["E_GPa"] * 1e9,
            E_std=values["E_std_GPa"] * 1e9, n=int(n),
            strength=None if strength is None else strength * 1e6,
            strength_std=None if strength_std is None else strength_std * 1e6, curve=curve, setup=setup))
    for i, a in enumerate(rows):
        for b in rows[:i]:
            if (abs(a.cu_vol_frac - b.cu_vol_frac) <= COMPOSITION_TOL and abs(a.porosity - b.porosity)
                    <= COMPOSITION_TOL and a.setup == b.setup):
                raise InputError(path, f"composition {a.cu_vol_frac:g} at porosity {a.porosity:g} in the same "
                                       f"set-up already given in row {b.row} (a repeated copper content needs "
                                       f"another porosity or another span_mm, b_mm, h_mm or rate_mm_s)", a.row,
                                 "cu_vol_frac")
    if len(rows) < min_rows:
        raise InputError(path, f"fewer than two compositions ({len(rows)} data rows): nothing to predict")
    if has_strength:
        measured = [r for r in rows if r.strength is not None]
        if measured and len(measured) < len(rows):
            empty = [r.row for r in rows if r.strength is None]
            raise InputError(path, f"strength given on some rows only: empty in row(s) "
                                   f"{', '.join(map(str, empty))} (fill every row, or leave the column empty)",
                             empty[0], "strength_MPa")
    if all(r.E_std == 0.0 for r in rows):
        raise InputError(path, "no row has a standard deviation: the band of the measured moduli is unknown",
                         rows[0].row, "E_std_GPa")
    if floored:
        warnings.append(f"{path}: standard deviation 0 or empty with n >= 2 in " + "; ".join(floored)
                        + f": replaced by the floor {std_floor:g} x the mean (--std-floor)")
    return Experiment(path=path, compositions=tuple(sorted(rows, key=lambda c: c.cu_vol_frac)),
                      warnings=tuple(warnings))


def _read_setup(cell, path, row):
    """span_mm, b_mm, h_mm, rate_mm_s of a row (empty or absent: Table 1's value), positive."""
    d, values = Setup(), {}
    for col, key in zip(SETUP_COLUMNS, ("span", "b", "h", "rate")):
        v = _optional_number(cell(col), path, row, col)
        if v is not None and v <= 0.0:
            raise InputError(path, f"{v:g} must be positive", row, col)
        values[key] = getattr(d, key) if v is None else v * 1e-3
    return Setup(**values)


def _checked_std(std, mean, n, std_floor, path, row, column, floored):
    """A measured standard deviation: None/0 with n >= 2 is an error (or the floor, recorded in `floored`);
    None with n = 1 is 0 (unknown: the pooled scatter stands in)."""
    if std is not None and std > 0.0:
        return std
    if n < 2:
        return 0.0
    if std_floor is None:
        raise InputError(path, f"standard deviation {'missing' if std is None else '0'} with n = {n} specimens: "
                               "the band would be zero (give the specimens' standard deviation, or pass "
                               "--std-floor to use a relative floor)", row, column)
    floored.append(f"row {row} column '{column}'")
    return std_floor * mean


def read_rows(path):
    """Rows to measure (the `next_measurement` rows of a diagnosis, for `gap twin --rows`): cu_vol_frac, porosity
    required; span_mm, b_mm, h_mm, rate_mm_s (empty: Table 1's) and n optional. Returns a list of dicts."""
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "file not found")
    reader = iter(_csv_lines(path))
    header = [h.strip() for h in (next(reader, None) or [])]
    for col in ("cu_vol_frac", "porosity"):
        if col not in header:
            raise InputError(path, "missing required column", 1, col)
    pos = {h: i for i, h in enumerate(header)}
    out = []
    for line_no, cell in _data_rows(reader, pos):
        cu = _number(cell("cu_vol_frac") or "", path, line_no, "cu_vol_frac")
        por = _number(cell("porosity") or "", path, line_no, "porosity")
        if not 0.0 < cu < 1.0 or not 0.0 <= por < 1.0 or cu + por >= 1.0:
            raise InputError(path, f"cu_vol_frac {cu:g} and porosity {por:g} must be fractions with "
                                   "cu + porosity < 1", line_no, "cu_vol_frac")
        setup = _read_setup(cell, path, line_no)
        n = _optional_number(cell("n"), path, line_no, "n")
        if n is not None and (n < 2 or n != int(n)):
            raise InputError(path, f"n = {n:g} must be a whole number >= 2", line_no, "n")
        out.append(dict(cu_vol_frac=cu, porosity=por, **setup.columns(), n=int(n or 5)))
    if not out:
        raise InputError(path, "no rows")
    return out


def merge_experiments(paths, out):
    """Write the rows of several EXP.csv files into one (`gap merge`): the union of their columns (an empty cell
    where a file has none: Table 1's test, no strength), curve_file paths made relative to the new file's
    folder. Every input is validated first; the merged file is validated again (duplicate rows are an error)."""
    out = Path(out)
    for p in paths:
        read_experiment(p, min_rows=1)
    header, rows = [], []
    for p in paths:
        p = Path(p)
        names, *lines = _csv_lines(p, [])
        names = [h.strip() for h in names]
        header += [h for h in names if h and h not in header]
        for cells in lines:
            if not any(c.strip() for c in cells):
                continue
            r = {k: v.strip() for k, v in zip(names, cells) if k}
            if r.get("curve_file"):
                c = Path(r["curve_file"])
                c = c if c.is_absolute() else (p.parent / c).resolve()
                try:
                    r["curve_file"] = str(c.relative_to(out.parent.resolve()))
                except ValueError:
                    r["curve_file"] = str(c)
            rows.append(r)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for r in rows:
            w.writerow([r.get(h, "") for h in header])
    return read_experiment(out)


# ------------------------------------------------------------------------------------------- CAMPAIGN.json
def default_calibration_fraction():
    bonds = json.loads((INPUTS / "table3_bonds.json").read_text())["bonds"]
    return float(bonds["calibrated_at_copper_vol_fraction"])


def default_base(calibrate_at):
    """The inputs/sample_*.json whose copper fraction is the (first) calibration composition."""
    for sample in sorted(INPUTS.glob("sample_*.json")):
        try:
            frac = json.loads(sample.read_text()).get("copper_vol_fraction")
        except (OSError, ValueError):
            continue
        if frac is not None and abs(float(frac) - calibrate_at) <= COMPOSITION_TOL:
            return sample
    return INPUTS / "sample_65.5.json"


def default_scale():
    try:
        from . import simulate
        from dataclasses import fields, MISSING
        for f in fields(simulate.Campaign):
            if f.name == "scale":
                if f.default is not MISSING:
                    return tuple(f.default)
                if f.default_factory is not MISSING:
                    return tuple(f.default_factory())
    except ImportError:
        pass
    return None


def _is_number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def read_campaign(path=None):
    """Read and validate CAMPAIGN.json (None: all defaults). Returns a CampaignSpec."""
    raw = {}
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise InputError(path, "file not found")
        try:
            raw = json.loads(path.read_text(encoding="utf-8-sig"))
        except json.JSONDecodeError as err:
            raise InputError(path, f"not valid JSON: {err.msg}", err.lineno) from None
        if not isinstance(raw, dict):
            raise InputError(path, "the campaign must be a JSON object {key: value}")
    fname = path if path is not None else "CAMPAIGN (defaults)"
    for key in raw:
        if key not in CAMPAIGN_KEYS:
            raise InputError(fname, f"unknown key (allowed: {', '.join(CAMPAIGN_KEYS)})", None, key)

    cal = raw.get("calibrate_at", [default_calibration_fraction()])
    if _is_number(cal):
        cal = [cal]
    if not isinstance(cal, list) or not cal or not all(_is_number(x) and 0.0 < x < 1.0 for x in cal):
        raise InputError(fname, "calibrate_at must be a non-empty list of fractions in (0, 1), e.g. [0.655]",
                         None, "calibrate_at")
    if any(not (CAL_MARGIN < x < 1.0 - CAL_MARGIN) for x in cal):
        raise InputError(fname, f"calibrate_at must lie in ({CAL_MARGIN:g}, {1 - CAL_MARGIN:g}): the coordination "
                                f"effect's reference packing takes beams {CAL_MARGIN:g} either side of it", None,
                         "calibrate_at")

    calibrate = raw.get("calibrate", ["E_b"])
    if (not isinstance(calibrate, list) or "E_b" not in calibrate
            or not all(isinstance(x, str) and x in CALIBRATABLE for x in calibrate)
            or len(set(calibrate)) != len(calibrate)):
        raise InputError(fname, 'calibrate must be ["E_b"] or ["E_b", "sigma_b"]', None, "calibrate")

    scale = raw.get("scale", None)
    if scale is not None:
        if not isinstance(scale, list) or len(scale) != 3 or not all(_is_number(x) and x > 0 for x in scale):
            raise InputError(fname, "scale must be three positive numbers [sx, sy, sz]", None, "scale")
        scale = tuple(float(x) for x in scale)
    else:
        scale = default_scale()

    seeds = raw.get("seeds", [1, 2, 3])
    if (not isinstance(seeds, list) or len(seeds) < 2
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
            or len(set(seeds)) != len(seeds)):
        raise InputError(fname, "seeds must be a list of at least two distinct non-negative integers "
                                "(their scatter is part of the band)", None, "seeds")

    if "base" in raw:
        if not isinstance(raw["base"], str) or not raw["base"]:
            raise InputError(fname, "base must be a path to a sample JSON file", None, "base")
        base = Path(raw["base"])
        if not base.is_absolute():
            candidates = ([path.parent / base] if path is not None else []) + [REPO_ROOT / base]
            base = next((c for c in candidates if c.is_file()), candidates[-1])
        if not base.is_file():
            raise InputError(fname, f"base sample '{raw['base']}' not found", None, "base")
    else:
        base = default_base(float(cal[0]))
    return CampaignSpec(path=path, calibrate_at=tuple(float(x) for x in cal), calibrate=tuple(calibrate),
                        scale=scale, seeds=tuple(seeds), base=base, calibrate_at_given="calibrate_at" in raw)


def default_calibration_row(experiment, campaign):
    """(campaign, warning): with calibrate_at not given and no row at Table 3's calibration composition, the
    campaign calibrated at the row nearest to it (a row of the default test set-up at the base sample's porosity
    where there is one), and a warning naming it; else the campaign unchanged and None."""
    if campaign.calibrate_at_given or any(experiment.index_of(f) is not None for f in campaign.calibrate_at):
        return campaign, None
    target, base_porosity = campaign.calibrate_at[0], _base_porosity(campaign.base)
    rows = [c for c in experiment.compositions if CAL_MARGIN < c.cu_vol_frac < 1.0 - CAL_MARGIN]
    preferred = ([c for c in rows if c.setup.is_default and abs(c.porosity - base_porosity) <= COMPOSITION_TOL]
                 or [c for c in rows if c.setup.is_default] or rows)
    if not preferred:
        return campaign, None
    chosen = min(preferred, key=lambda c: (abs(c.cu_vol_frac - target), c.row))
    warning = (f"{experiment.path}: no row at Table 3's calibration composition {100 * target:g} vol.% Cu: "
               f"calibrated at {100 * chosen.cu_vol_frac:g} % (row {chosen.row}), the nearest "
               f"(set calibrate_at in CAMPAIGN.json to choose)")
    return replace(campaign, calibrate_at=(chosen.cu_vol_frac,)), warning


def check_consistent(experiment, campaign):
    """The calibration compositions must be rows of EXP.csv and leave at least one to predict."""
    cal_rows = []
    base_porosity = _base_porosity(campaign.base)
    for frac in campaign.calibrate_at:
        i = experiment.index_of(frac, base_porosity)
        if i is None:
            present = ", ".join(f"{c.cu_vol_frac:g}" for c in experiment.compositions)
            raise InputError(experiment.path, f"calibration composition {frac:g} (calibrate_at in "
                                              f"{campaign.path or 'the campaign defaults'}) is absent (the rows "
                                              f"have {present}: calibrate_at must be one of them)",
                             None, "cu_vol_frac")
        cal_rows.append(i)
    if len(set(cal_rows)) >= len(experiment.compositions):
        raise InputError(experiment.path, "every composition is a calibration composition: nothing to predict",
                         None, "cu_vol_frac")
    if "sigma_b" in campaign.calibrate:
        for i in cal_rows:
            c = experiment.compositions[i]
            if c.strength is None:
                raise InputError(experiment.path, 'calibrate has "sigma_b" but the calibration composition has '
                                                  'no strength', c.row, "strength_MPa")
    return sorted(set(cal_rows))


def _base_porosity(base):
    try:
        return float(json.loads(Path(base).read_text()).get("porosity", 0.05))
    except (OSError, ValueError, TypeError):
        return 0.05


def load_inputs(experiment_path, campaign_path, std_floor=None):
    """Both files, validated against each other: (Experiment, CampaignSpec, calibration row indices)."""
    campaign = read_campaign(campaign_path)
    experiment = read_experiment(experiment_path, std_floor)
    campaign, warning = default_calibration_row(experiment, campaign)
    if warning:
        experiment = replace(experiment, warnings=experiment.warnings + (warning,))
    return experiment, campaign, check_consistent(experiment, campaign)
