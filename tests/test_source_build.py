"""Source-tree route: LIGGGHTS 3.8.0 built from source with the style files
compiled in (tools/build_liggghts_source.sh) must run the canonical
two-particle axial-stretch deck and agree with the plugin driver
build/liggghts-bpm to 1e-10 (relative).

Self-contained (no conftest helpers).  Slow: a cold build takes ~15-20 min
on two cores, a ccache-warm one ~5-8 min (every run starts from a pristine
tree; lammps.cpp and the style files are recompiled).

Environment knobs:
  LIGGGHTS_BPM_JOBS=N            make/cmake parallelism (default: min(2, nproc))
  LIGGGHTS_BPM_REUSE_SRC_BUILD=1 reuse build/liggghts-src/liggghts-bpm-src if
                                 it is newer than every src_plugin/ style file
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "tools" / "build_liggghts_source.sh"
BUILD = ROOT / "build"
SRC_BUILD_DIR = BUILD / "liggghts-src"
SRC_EXE = SRC_BUILD_DIR / "liggghts-bpm-src"
DRIVER = BUILD / "liggghts-bpm"
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "liggghts-bpm"
TARBALL = CACHE / "liggghts_3.8.0+repack1.orig.tar.xz"

BUILD_TIMEOUT = 40 * 60
RUN_TIMEOUT = 300
JOBS = os.environ.get("LIGGGHTS_BPM_JOBS") or str(min(2, os.cpu_count() or 1))

# canonical two-particle axial stretch
R = 15e-6            # particle radius [m]
RHO = 8930.0         # copper density [kg/m^3]
LC = 40e-6           # centre distance [m]
V = 0.05             # each particle moves apart with |v| [m/s]
DT = 1e-9
NSTEPS = 3000
X1_0 = -LC / 2

DATA = f"""\
liggghts-bpm source-build test: two copper spheres, one bond

2 atoms
1 bonds
1 atom types
1 bond types

-5.0e-4 5.0e-4 xlo xhi
-5.0e-4 5.0e-4 ylo yhi
-5.0e-4 5.0e-4 zlo zhi

Atoms

1 1 {X1_0!r} 0.0 0.0 {2 * R!r} {RHO!r} 1
2 1 {LC / 2!r} 0.0 0.0 {2 * R!r} {RHO!r} 1

Velocities

1 {-V!r} 0.0 0.0 0.0 0.0 0.0
2 {V!r} 0.0 0.0 0.0 0.0 0.0

Bonds

1 1 1 2
"""

DECK = f"""\
units           si
atom_style      hybrid sphere molecular
atom_modify     map array sort 0 0.0
boundary        f f f
newton          off on
communicate     single cutoff 1e-4 vel yes
read_data       stretch.data
neighbor        2e-5 bin
neigh_modify    delay 0 every 1 check yes

pair_style      none
bond_style      musen/elastic length center
bond_coeff      1 6e9 0.3 150e6 150e6 20e-6

fix             integ all nve/sphere
timestep        {DT!r}
thermo          1000
run             {NSTEPS}

variable        x1 equal x[1]
variable        dx1 equal x[1]-({X1_0!r})
print           "BPM_X1 ${{x1}}"
print           "BPM_DX1 ${{dx1}}"
"""

X1_RE = re.compile(r"^BPM_X1\s+(\S+)\s*$", re.M)
DX1_RE = re.compile(r"^BPM_DX1\s+(\S+)\s*$", re.M)


def _env():
    env = dict(os.environ)
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
    env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    return env


def _tail(text, n=6000):
    return text[-n:] if len(text) > n else text


def _style_files():
    d = ROOT / "src_plugin"
    return sorted(list(d.glob("*.cpp")) + list(d.glob("*.h")))


def _reusable_src_build():
    if os.environ.get("LIGGGHTS_BPM_REUSE_SRC_BUILD") != "1" or not SRC_EXE.exists():
        return False
    built = SRC_EXE.resolve().stat().st_mtime
    return all(f.stat().st_mtime < built for f in _style_files() + [SCRIPT])


@pytest.fixture(scope="module")
def source_exe():
    """Build LIGGGHTS from source with the style files (or reuse, see above)."""
    if not shutil.which("mpicxx"):
        pytest.fail("mpicxx not found (apt-get install g++ libopenmpi-dev openmpi-bin make)")
    if not _style_files():
        pytest.fail("no style files in src_plugin/ yet")
    if not _reusable_src_build():
        cmd = ["bash", str(SCRIPT), "--build-dir", str(SRC_BUILD_DIR), "--jobs", JOBS]
        if TARBALL.is_file():
            cmd += ["--tarball", str(TARBALL)]   # else the script downloads it
        try:
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                                  errors="replace", timeout=BUILD_TIMEOUT, env=_env())
        except subprocess.TimeoutExpired as exc:
            def _s(b):
                return b.decode(errors="replace") if isinstance(b, bytes) else (b or "")
            pytest.fail(f"source build exceeded {BUILD_TIMEOUT}s:\n"
                        + _tail(_s(exc.stdout) + _s(exc.stderr)))
        out = proc.stdout + proc.stderr
        assert proc.returncode == 0, (f"{' '.join(cmd)} failed ({proc.returncode}):\n"
                                      + _tail(out))
        assert f"LIGGGHTS_BPM_SRC_EXE={SRC_EXE}" in proc.stdout, _tail(out)
    assert SRC_EXE.exists(), f"{SRC_EXE} missing after the build"
    assert os.access(SRC_EXE.resolve(), os.X_OK), f"{SRC_EXE} is not executable"
    return SRC_EXE


@pytest.fixture(scope="module")
def driver_exe():
    """The plugin driver build/liggghts-bpm; built with cmake only if missing
    (an existing driver is used as it is: the other deck tests keep it current)."""
    if not DRIVER.exists():
        if not shutil.which("cmake"):
            pytest.fail("cmake not found; cannot build the plugin driver")
        cmds = [] if (BUILD / "CMakeCache.txt").exists() else \
            [["cmake", "-S", str(ROOT), "-B", str(BUILD)]]
        cmds.append(["cmake", "--build", str(BUILD), "-j", JOBS])
        for cmd in cmds:
            proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                                  errors="replace", timeout=BUILD_TIMEOUT)
            assert proc.returncode == 0, (f"{' '.join(cmd)} failed:\n"
                                          + _tail(proc.stdout + proc.stderr))
    assert DRIVER.exists(), f"{DRIVER} missing after the cmake build"
    return DRIVER


def run_stretch(exe, workdir):
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "stretch.data").write_text(DATA)
    (workdir / "in.stretch").write_text(DECK)
    proc = subprocess.run([str(exe), "-in", "in.stretch", "-log", "log.liggghts"],
                          cwd=workdir, capture_output=True, text=True, errors="replace",
                          timeout=RUN_TIMEOUT, env=_env())
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0 and "ERROR" not in out, \
        f"{exe} failed on the stretch deck ({proc.returncode}):\n" + _tail(out)
    m = X1_RE.findall(out)
    d = DX1_RE.findall(out)
    assert m and d, f"no 'BPM_X1 <value>' line in the output of {exe}:\n" + _tail(out)
    return float(m[-1]), float(d[-1]), out


def test_source_executable_has_the_styles(source_exe):
    nm = shutil.which("nm")
    if nm is None:
        pytest.fail("nm not available")
    syms = subprocess.run([nm, "-C", str(source_exe.resolve())], capture_output=True,
                          text=True, errors="replace", check=True).stdout
    assert "BondMusenElastic::" in syms


def test_source_build_runs_axial_stretch(source_exe, tmp_path):
    x1, _, out = run_stretch(source_exe, tmp_path / "src")
    assert "LIGGGHTS (Version" in out
    assert math.isfinite(x1)
    # the bond must have acted: free flight would put atom 1 at x_free,
    # the bond pulls it back towards atom 2 (it stays between the two).
    x_free = X1_0 - V * DT * NSTEPS
    assert x_free < x1 < 0.0, (x1, x_free)
    assert abs(x1 - x_free) > 1e-3 * V * DT * NSTEPS, (x1, x_free)


def test_source_build_matches_plugin_driver(source_exe, driver_exe, tmp_path):
    x_src, dx_src, _ = run_stretch(source_exe, tmp_path / "src")
    x_plg, dx_plg, _ = run_stretch(driver_exe, tmp_path / "plugin")
    print(f"x1 source-built = {x_src!r}, plugin driver = {x_plg!r}")
    print(f"x1 - x1(0): source-built = {dx_src!r}, plugin driver = {dx_plg!r}")
    assert x_src == pytest.approx(x_plg, rel=1e-10, abs=0.0)
    # x1 itself hardly moves (|dx1| ~ 1e-5 |x1|), so also compare the
    # displacement; same IEEE arithmetic, only -O2 (make auto) vs -O3 (cmake)
    assert dx_src == pytest.approx(dx_plg, rel=1e-8, abs=0.0)
