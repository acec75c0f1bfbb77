"""`softbead.sweep`: a two-point sweep's table and directory, as
`softbead sweep` lays it out."""

from pathlib import Path

import numpy as np

import softbead


def test_two_point_sweep(tiny):
    settings = dict(tiny, **{"run.strain": 0.2})
    table = softbead.sweep({"particle.capillary": [0.1, 0.2]}, settings, jobs=2, out="sw",
                           progress=False)
    assert list(table["case"]) == ["capillary=0.1", "capillary=0.2"]
    assert list(table["status"]) == ["finished", "finished"]
    d = np.asarray(table["D_final"], dtype=float)
    assert 0 < d[0] < d[1]  # a softer particle deforms more
    for name in table["case"]:
        assert (Path("sw") / name / "series.csv").is_file()
    assert Path("sw/summary.csv").is_file() and Path("sw/sweep.json").is_file()
    # Each case is the run of its settings.
    single = softbead.run(dict(settings, **{"particle.capillary": 0.2}), out="one",
                          progress=False)
    assert d[1] == single.series["D"][-1]
    # Again: nothing to run, the same table.
    again = softbead.sweep({"particle.capillary": [0.1, 0.2]}, settings, out="sw",
                           progress=False)
    assert np.array_equal(np.asarray(again["D_final"], dtype=float), d)
