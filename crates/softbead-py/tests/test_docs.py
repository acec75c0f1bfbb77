"""The example of docs/PYTHON.md ("Run, plot D against strain, sweep") runs
as written (with matplotlib, or a stand-in that records the plot when
matplotlib is not installed)."""

import re
import sys
import types
from pathlib import Path

import numpy as np

from conftest import REPO


def example():
    text = (REPO / "docs" / "PYTHON.md").read_text()
    section = text.split("## Run, plot D against strain, sweep", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1
    return blocks[0]


def stand_in_matplotlib(calls):
    """A `matplotlib` whose pyplot records its calls."""
    matplotlib = types.ModuleType("matplotlib")
    matplotlib.use = lambda backend: None
    pyplot = types.ModuleType("matplotlib.pyplot")
    for name in ["plot", "xlabel", "ylabel", "savefig"]:
        setattr(pyplot, name, lambda *args, _name=name, **kw: calls.append((_name, args)))
    matplotlib.pyplot = pyplot
    return {"matplotlib": matplotlib, "matplotlib.pyplot": pyplot}


def test_the_docs_example_runs(monkeypatch):
    calls = []
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        for name, module in stand_in_matplotlib(calls).items():
            monkeypatch.setitem(sys.modules, name, module)
    namespace = {}
    exec(compile(example(), "docs/PYTHON.md", "exec"), namespace)
    run, table = namespace["run"], namespace["table"]
    assert run.summary["status"] == "finished"
    assert len(table["case"]) == 2
    assert Path("sweeps/ca/summary.csv").is_file()
    if calls:
        (name, (strain, d)), = [c for c in calls if c[0] == "plot"]
        assert np.array_equal(d, run.series["D"]) and len(strain) == 10
    else:
        assert Path("D.png").is_file()
