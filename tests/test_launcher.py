"""The one LIGGGHTS launcher (liggghts_bpm.launcher): command lines,
progress events parsed from thermo lines, failures and the timeout."""
import sys

import pytest

from liggghts_bpm import launcher


def test_command_lines():
    cmd = launcher.liggghts_command("lmp", "in.deck", {"a": 1.5e-9, "n": 3, "f": "x.data"},
                                    log="log.x", screen="none")
    assert cmd == ["lmp", "-in", "in.deck", "-log", "log.x", "-screen", "none",
                   "-var", "a", repr(1.5e-9), "-var", "n", "3", "-var", "f", "x.data"]
    full = launcher.mpirun_command(2, cmd, export=["LD_LIBRARY_PATH"], bind_to_none=True)
    assert full[:3] == ["mpirun", "--allow-run-as-root", "--oversubscribe"]
    assert full[3:9] == ["--bind-to", "none", "-np", "2", "-x", "LD_LIBRARY_PATH"]
    assert full[9:] == cmd


def fake_run(tmp_path, script, **kw):
    return launcher.run([sys.executable, "-c", script], tmp_path, **kw)


def test_progress_events_from_thermo_lines(tmp_path):
    script = ("print('Step CPULeft v')\n"
              "for s in (0, 50, 100): print(f'{s} {100 - s}.0 {s / 10}')\n"
              "print('Loop time of 1 on 1 procs')")
    events = []
    res = fake_run(tmp_path, script, thermo_columns=3, nsteps=100, eta_column=1,
                   on_progress=events.append, output_file=tmp_path / "out.txt")
    assert [e.step for e in events] == [0, 50, 100]
    assert [e.eta for e in events] == [100.0, 50.0, 0.0]
    assert events[1].fraction == 0.5 and events[2].row == [100.0, 0.0, 10.0]
    assert not res.failed and "Loop time" in (tmp_path / "out.txt").read_text()


def test_failures_raise_with_the_output(tmp_path):
    with pytest.raises(launcher.LaunchError, match="exit status 3"):
        fake_run(tmp_path, "print('boom'); raise SystemExit(3)")
    with pytest.raises(launcher.LaunchError, match="ERROR: bad deck"):
        fake_run(tmp_path, "print('ERROR: bad deck')")
    res = fake_run(tmp_path, "print('ERROR: bad deck')", check=False)
    assert res.failed and res.returncode == 0


def test_timeout_stops_a_silent_job(tmp_path):
    res = fake_run(tmp_path, "import time; time.sleep(60)", timeout=1, check=False)
    assert res.timed_out and res.failed
    with pytest.raises(launcher.LaunchError, match="timed out"):
        fake_run(tmp_path, "import time; time.sleep(60)", timeout=1)
