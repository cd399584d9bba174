"""`tools/bpm`: every subcommand has --help; --json - gives the result on
stdout, --quiet nothing."""
import json
import subprocess

import pytest

from conftest import ROOT

BPM = ROOT / "tools" / "bpm"
COMMANDS = ["generate", "static", "bend", "fourpoint", "analyse", "pictures", "study", "predict",
            "collect", "lattice", "tension", "tension-analyse"]


def bpm(*args, cwd=None):
    return subprocess.run([str(BPM), *map(str, args)], capture_output=True, text=True, cwd=cwd)


@pytest.mark.parametrize("command", COMMANDS)
def test_help(command):
    p = bpm(command, "--help")
    assert p.returncode == 0, p.stderr
    assert f"usage: bpm {command}" in p.stdout
    assert "--quiet" in p.stdout and "--json FILE" in p.stdout


def test_json_and_quiet(tmp_path):
    args = ["lattice", "--shape", "5", "3", "3", "--out", tmp_path / "a.data",
            "--summary", tmp_path / "a.json"]
    p = bpm(*args, "--json", "-")
    assert p.returncode == 0, p.stderr
    res = json.loads(p.stdout)
    assert res["particles"] == 45 and res["bonds"] == 4 * 9 + 5 * (2 * 3 + 3 * 2)
    assert res == json.loads((tmp_path / "a.json").read_text())
    q = bpm(*args, "--quiet")
    assert q.returncode == 0 and q.stdout == "" and q.stderr == ""
    assert bpm("static", "--data", tmp_path / "missing.data").returncode == 2
