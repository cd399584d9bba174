"""The Python side as Python users take it: `pip install --no-build-isolation -e .` (pyproject.toml, setuptools
from Debian, no network) into a fresh virtual environment gives `import liggghts_bpm` from any directory and a
`bpm` command that writes what tools/bpm writes."""
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    env_dir = tmp_path_factory.mktemp("venv")
    try:
        venv.EnvBuilder(system_site_packages=True, with_pip=True).create(env_dir)
    except Exception as err:                                   # noqa: BLE001 (ensurepip missing)
        pytest.skip(f"cannot create a virtual environment with pip here: {err}")
    pip = subprocess.run([str(env_dir / "bin" / "python"), "-m", "pip", "install", "--no-build-isolation",
                          "--no-index", "-e", str(ROOT)], capture_output=True, text=True)
    assert pip.returncode == 0, pip.stdout + pip.stderr
    return env_dir


def test_import_and_help_from_another_directory(installed, tmp_path):
    py = installed / "bin" / "python"
    where = subprocess.run([str(py), "-c", "import liggghts_bpm; print(liggghts_bpm.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert Path(where) == ROOT / "tools" / "liggghts_bpm" / "__init__.py"
    ours = subprocess.run([str(installed / "bin" / "bpm"), "--help"], cwd=tmp_path, capture_output=True, text=True)
    tools = subprocess.run([sys.executable, str(ROOT / "tools" / "bpm"), "--help"], cwd=tmp_path,
                           capture_output=True, text=True)
    assert ours.returncode == 0 and ours.stdout == tools.stdout and "generate" in ours.stdout


def test_generate_equals_tools_bpm(installed, tmp_path):
    args = ["generate", "--params", str(ROOT / "inputs" / "sample_65.5.json"), "--scale", "0.3", "0.4", "0.5",
            "--seed", "3", "--flat-faces", "--quiet"]
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir(), b.mkdir()
    subprocess.run([str(installed / "bin" / "bpm"), *args, "--out", "beam.data", "--summary", "beam.json"],
                   cwd=a, check=True, capture_output=True)
    subprocess.run([sys.executable, str(ROOT / "tools" / "bpm"), *args, "--out", "beam.data", "--summary",
                    "beam.json"], cwd=b, check=True, capture_output=True)
    assert (a / "beam.data").read_bytes() == (b / "beam.data").read_bytes()
    assert (a / "beam.data").stat().st_size > 10000
