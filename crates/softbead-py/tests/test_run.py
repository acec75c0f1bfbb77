"""`softbead.run` against `softbead run`: the same run directory, the same
numbers; bad settings refused with the program's message; a run the program
resumes; Ctrl-C stopping a run with its checkpoint."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import softbead
from conftest import TINY, sets


def test_run_gives_the_programs_d(softbead_bin):
    # The check, on the built-in default case: D after strain 0.4.
    run = softbead.run({"run.strain": 0.4}, out="py", progress=False)
    subprocess.run(
        [softbead_bin, "run", "--set", "run.strain=0.4", "--out", "cli", "--quiet"], check=True
    )
    cli = np.genfromtxt("cli/series.csv", delimiter=",", names=True)
    assert run.status == "finished"
    assert run.series["D"][-1] == cli["D"][-1]
    # The whole series, byte for byte, and the same resolved config.
    assert Path("py/series.csv").read_bytes() == Path("cli/series.csv").read_bytes()
    assert Path("py/config.toml").read_text() == Path("cli/config.toml").read_text()
    assert run.summary["final"]["D"] == cli["D"][-1]
    assert run.summary["steps"] == 10


def test_series_columns_and_summary(tiny):
    run = softbead.run(tiny, out="tiny", progress=False)
    series = run.series
    assert list(series.keys()) == list(softbead.SERIES_COLUMNS)
    assert len(series["step"]) == 10
    assert np.all(np.diff(series["strain"]) > 0)
    assert run.summary["status"] == "finished"
    assert run.dir == "tiny"


def test_a_bad_key_raises_value_error_with_the_programs_message(softbead_bin):
    with pytest.raises(ValueError) as error:
        softbead.run({"particle.capilary": 0.2}, out="bad", progress=False)
    cli = subprocess.run(
        [softbead_bin, "run", "--set", "particle.capilary=0.2", "--out", "bad-cli"],
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 2
    assert cli.stderr == f"error: {error.value}\n"
    assert "particle.capillary" in str(error.value)  # the suggestion


def test_a_value_out_of_range_raises_value_error():
    with pytest.raises(ValueError, match="domain.confinement"):
        softbead.Simulation({"domain.confinement": 1.5})
    with pytest.raises(TypeError):
        softbead.run({"run.strain": [1, 2]})


def test_the_program_resumes_a_python_run(softbead_bin, tiny):
    run = softbead.run(dict(tiny, **{"run.strain": 0.2}), out="short", progress=False)
    subprocess.run(
        [softbead_bin, "resume", run.dir, "--set", "run.strain=0.4", "--quiet"], check=True
    )
    straight = softbead.run(tiny, out="straight", progress=False)
    assert Path("short/series.csv").read_bytes() == Path("straight/series.csv").read_bytes()
    # And the module resumes one too (a finished run, to a larger strain).
    longer = softbead.resume("straight", {"run.strain": 0.48}, progress=False)
    assert len(longer.series["D"]) == 12


def test_ctrl_c_stops_a_run_after_a_checkpoint(tiny):
    settings = dict(tiny, **{"run.strain": 40, "run.checkpoint_every": 1000})
    script = (
        "import softbead, sys\n"
        "try:\n"
        f"    softbead.run({settings!r}, out='long', progress=False)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted'); sys.exit(3)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    series = Path("long/series.csv")
    deadline = time.monotonic() + 120
    while not (series.exists() and len(series.read_text().splitlines()) >= 3):
        assert child.poll() is None and time.monotonic() < deadline, "the run did not start"
        time.sleep(0.1)
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=120)
    assert child.returncode == 3 and out.strip() == "interrupted"
    summary = json.loads(Path("long/summary.json").read_text())
    assert summary["status"] == "interrupted"
    # The checkpoint is that of the last step taken, not the step-0 one.
    step = summary["checkpoint"]["step"]
    assert step >= 2 and step == summary["steps"]
