"""The one LIGGGHTS launcher (liggghts_bpm.launcher): command lines,
progress events parsed from thermo lines, failures and the timeout."""
import io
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
    res = fake_run(tmp_path, script, watch=launcher.ThermoWatch(3, 100, 1, events.append),
                   output_file=tmp_path / "out.txt")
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


class TtyBuffer(io.StringIO):
    """A stream that says it is a terminal."""
    def isatty(self):
        return True


THERMO_RUN = ("print('Step CPULeft v')\n"
              "for s in range(0, 5001, 50): print(f'{s} {(5000 - s) / 100} {s / 10}')\n"
              "print('Loop time of 1 on 1 procs')")


def test_progress_off_a_terminal_is_plain_lines(tmp_path):
    """stdout of a batch job or a pipe: a plain line at every 10 % of the run
    (step, percentage, ETA), no carriage returns (101 thermo lines)."""
    buf = io.StringIO()
    show = launcher.progress_printer(lambda ev: f"v {ev.row[2]:g}", stream=buf)
    fake_run(tmp_path, THERMO_RUN, watch=launcher.ThermoWatch(3, 5000, 1, show))
    show.finish()
    text = buf.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 10, lines
    assert lines[0] == "  step 500/5000 ( 10.0 %), ETA 00:00:45, v 50"
    assert lines[-1].startswith("  step 5000/5000 (100.0 %), ETA 00:00:00")
    assert all("ETA" in ln for ln in lines)


def test_progress_off_a_terminal_without_step_count(tmp_path):
    """no step count known: a plain line at most every `every_seconds`."""
    buf = io.StringIO()
    show = launcher.progress_printer(stream=buf, every_seconds=1e9)
    for s in range(0, 1000, 10):
        show(launcher.Progress(s, None, s / 100, None))
    assert buf.getvalue() == ""
    show = launcher.progress_printer(stream=buf, every_seconds=2.0)
    for s in range(0, 1000, 10):
        show(launcher.Progress(s, None, s / 100, None))
    assert "\r" not in buf.getvalue() and len(buf.getvalue().splitlines()) == 4


def test_progress_on_a_terminal_updates_one_line(tmp_path):
    buf = TtyBuffer()
    show = launcher.progress_printer(stream=buf)
    fake_run(tmp_path, THERMO_RUN, watch=launcher.ThermoWatch(3, 5000, 1, show))
    text = buf.getvalue()
    assert text.count("\r") == 101 and "\n" not in text
    assert text.endswith("\r  step 5000/5000 (100.0 %), ETA 00:00:00   ")
    show.finish()
    assert buf.getvalue().endswith("\n")
