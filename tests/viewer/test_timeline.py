"""The mode timeline names the sliding contacts of a stage; scenes without slide keep
their labels."""

from __future__ import annotations

from locoman.common.scenario_files import load_scenario
from locoman.viewer.plot import figure
from locoman.viewer.timeline import bands
from tests.workers.test_validate import resting
from tests.workers.test_validate_sliding import sliding


def test_sliding_stages_are_named():
    """The hand-made sliding box: both slide stages say ``box_bottom slides`` (also in the
    plot's band text), the final sticking mode does not."""
    traj = sliding(load_scenario("table_push"))
    b = bands(traj)
    assert [x.sliding for x in b] == [("box_bottom",), ("box_bottom",), ()]
    assert b[0].label == "c0 start · box_bottom slides"
    assert b[1].to_dict()["sliding"] == ["box_bottom"]
    texts = [t.get_text() for t in figure(traj).axes[0].texts]
    assert sum("box_bottom slides" in t for t in texts) == 2


def test_labels_without_slide_are_unchanged():
    """A scenario-1 file's bands carry no sliding names and read as before."""
    sc = load_scenario("scenario1")
    b = bands(resting(sc, (0.75, 0.0, sc.table.top + 0.125)))
    assert all(x.sliding == () for x in b)
    assert b[0].label == "c0 start" and b[1].label == "c1 unchanged"
