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


def test_sliding_contacts_wear_a_disc_in_the_3d_view():
    """The box_bottom disc is shown (scale 1) on every interval of a slide stage (the
    last key repeats the last interval), the feet's discs stay hidden, and in a scene
    without slide every disc is hidden; the legend lists the sliding interface."""
    import numpy as np

    from locoman.viewer import scene
    from locoman.viewer.page import Playback, page_data

    traj = sliding(load_scenario("table_push"))
    k = traj.interfaces.index("box_bottom")
    scale = np.array(scene._contact_clips(traj, k, 1.0)["slide"].tracks["scale"].values)
    rows = [*range(traj.n_intervals), traj.n_intervals - 1]
    slides = np.array([traj.mode_index[i] < 2 for i in rows])
    assert slides.any() and np.all(scale[slides] == 1.0)
    assert np.all(scale[~slides] == scene.HIDDEN)
    foot = traj.interfaces.index("left_foot")
    feet = np.array(scene._contact_clips(traj, foot, 1.0)["slide"].tracks["scale"].values)
    assert np.all(feet == scene.HIDDEN)
    sc = load_scenario("scenario1")
    still = resting(sc, (0.75, 0.0, sc.table.top + 0.125))
    for j in range(len(still.interfaces)):
        ring = scene._contact_clips(still, j, 1.0)["slide"].tracks["scale"].values
        assert np.all(np.array(ring) == scene.HIDDEN)
    assert page_data([Playback("1", "push", traj)])["solutions"][0]["sliding"] == ["box_bottom"]
