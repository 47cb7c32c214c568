"""The playback page of a real solve (scenario 1's lift) in Chromium at two window sizes:
the camera frames robot, box and table over the whole motion, palm force arrows are
legible, and the time label always names the pose on screen (also after a loop wrap)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from locoman.common.trajectory import Trajectory
from locoman.viewer.forces import force_magnitudes, interface_kind
from tests.viewer.browser import open_page

SIZES = [(800, 500), (1600, 900)]
#: How long [px] a palm's force arrow must be at its largest force, at 800×500.
PALM_PIXELS = 40

#: NDC corners (x, y, z in [-1, 1] when inside the frame) of every robot mesh's, the box's
#: and the table's bounding box, projected with the page's camera.
PROJECT = """(() => {
  const v = locoman.viewer, cam = v.camera;
  v.scene.updateMatrixWorld(true);
  cam.updateMatrixWorld();
  const P = cam.position.constructor;
  const find = (p) => v.scene_tree.find([...p, "<object>"]).object;
  const corners = (obj) => {
    const g = obj.geometry;
    if (!g.boundingBox) g.computeBoundingBox();
    const b = g.boundingBox, out = [];
    for (const x of [b.min.x, b.max.x]) for (const y of [b.min.y, b.max.y])
      for (const z of [b.min.z, b.max.z])
        out.push(new P(x, y, z).applyMatrix4(obj.matrixWorld).project(cam).toArray());
    return out;
  };
  const names = Object.keys(v.scene_tree.find(["locoman", "robot"]).children);
  const bounds = [];  // the page's bounds (world, z up) in three.js's frame (y up)
  for (const [lo, hi] of locoman.bounds) for (const x of [lo[0], hi[0]])
    for (const y of [lo[1], hi[1]]) for (const z of [lo[2], hi[2]])
      bounds.push(new P(x, z, -y).project(cam).toArray());
  return {
    bounds,
    robot: names.flatMap((n) => corners(find(["locoman", "robot", n]))),
    box: corners(find(["locoman", "box"])),
    table: corners(find(["locoman", "table"])),
  };
})()"""

#: Screen length [px] of an interface's force arrow: contact point to the arrow head's tip.
ARROW_PIXELS = """((name) => {
  const v = locoman.viewer, cam = v.camera;
  v.scene.updateMatrixWorld(true);
  cam.updateMatrixWorld();
  const P = cam.position.constructor;
  const c = v.renderer.domElement;
  const px = (part) => {
    const p = v.scene_tree.find(["locoman", "contacts", name, part]).object.getWorldPosition(new P());
    const n = p.project(cam);
    return [(n.x + 1) / 2 * c.clientWidth, (1 - n.y) / 2 * c.clientHeight];
  };
  const [a, b] = [px("point"), px("head")];
  return Math.hypot(a[0] - b[0], a[1] - b[1]);
})"""

BOX = 'locoman.viewer.scene_tree.find(["locoman", "box"]).object.position.toArray()'
LABEL = "document.getElementById('lm-time').textContent"


@pytest.fixture(scope="module")
def framed(lift_page):
    """Per window size: projected corners at start, middle and end, and the page's errors."""
    out = {}
    for w, h in SIZES:
        with open_page(lift_page, {"width": w, "height": h}, "paused") as page:
            shots = {}
            for name, t in (
                ("start", "0"),
                ("middle", "locoman.duration / 2"),
                ("end", "locoman.duration"),
            ):
                page.js(f"locoman.seek({t})")
                shots[name] = page.js(PROJECT)
            out[(w, h)] = {"shots": shots, "errors": list(page.errors)}
    return out


@pytest.mark.parametrize("size", SIZES, ids=[f"{w}x{h}" for w, h in SIZES])
@pytest.mark.parametrize("moment", ["start", "middle", "end"])
def test_robot_box_and_table_are_inside_the_frame(framed, size, moment):
    """Every corner of every robot mesh's, the box's and the table's bounding box (so the
    table top too) projects inside the frame and in front of the camera; the boxes that
    hold the whole motion fill at least 85 % of the frame's width or height."""
    shot = framed[size]["shots"][moment]
    assert framed[size]["errors"] == []
    for body in ("robot", "box", "table"):
        ndc = np.array(shot[body])
        assert (np.abs(ndc[:, :2]) <= 1.0).all(), (body, ndc[:, :2].min(0), ndc[:, :2].max(0))
        assert (np.abs(ndc[:, 2]) < 1.0).all(), body  # between the near and far planes
    bounds = np.array(shot["bounds"])[:, :2]
    assert (np.abs(bounds) <= 1.0).all()
    span = bounds.max(axis=0) - bounds.min(axis=0)  # of 2 each
    assert span.max() > 1.7, span


def test_camera_refits_on_resize(lift_page):
    """Shrinking the window from 1600×900 to 800×500 refits the camera: the bodies stay
    inside the smaller frame."""
    with open_page(lift_page, {"width": 1600, "height": 900}, "paused") as page:
        page.js("locoman.seek(locoman.duration / 2)")
        page.page.set_viewport_size({"width": 800, "height": 500})
        page.page.wait_for_function(
            "locoman.viewer.renderer.domElement.clientWidth === 800", timeout=10000
        )
        page.js("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        shot = page.js(PROJECT)
        assert page.errors == []
    for body in ("robot", "box", "table"):
        assert (np.abs(np.array(shot[body])[:, :2]) <= 1.0).all(), body


def test_palm_arrows_are_legible_and_the_legend_gives_each_scale(lift_page, lift_file):
    """At the largest palm force, both palm arrows are longer than PALM_PIXELS at 800×500;
    the legend gives one N-per-cm scale per interface kind, hands finer than feet."""
    traj = Trajectory.load(lift_file)
    mags = force_magnitudes(traj)
    hands = [k for k, n in enumerate(traj.interfaces) if interface_kind(traj, n) == "hands"]
    assert len(hands) == 2
    i = int(np.argmax(mags[:, hands].min(axis=1)))  # the interval where both palms push most
    t = 0.5 * (traj.t[i] + traj.t[i + 1])
    with open_page(lift_page, {"width": 800, "height": 500}, f"t={t}") as page:
        lengths = [page.js(f"{ARROW_PIXELS}({traj.interfaces[k]!r})") for k in hands]
        scales = page.js(
            """[...document.querySelectorAll('#lm-arrows .lm-scale')].map(
                 (s) => [s.dataset.kind, Number(s.dataset.newtonPerCm)])"""
        )
        assert page.errors == []
    assert min(lengths) > PALM_PIXELS, (lengths, mags[i, hands])
    scale = dict(scales)
    assert set(scale) == {"feet", "hands", "box"}, scales
    assert scale["hands"] < scale["feet"], scale


def _label_time(text: str) -> float:
    m = re.fullmatch(r"t = (\d+\.\d\d) / (\d+\.\d\d) s", text)
    assert m, text
    return float(m[1])


def _box_at(traj: Trajectory, t: float) -> np.ndarray:
    """The box's position [m] at t, as the page interpolates it (linear between knots)."""
    pos = np.asarray(traj.object_pose)[:, :3]
    return np.array([np.interp(t, traj.t, pos[:, j]) for j in range(3)])


def _box_tolerance(traj: Trajectory) -> float:
    """What the label's rounding to 0.01 s allows [m]: half a hundredth at the box's top speed."""
    pos = np.asarray(traj.object_pose)[:, :3]
    speed = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(traj.t)
    return 0.005 * float(speed.max()) + 1e-4


def test_label_names_the_pose_on_screen_across_a_loop_wrap(lift_page, lift_file):
    """Playing across the end with loop on: at every sample the canvas last drew the time the
    label shows, and once paused after the wrap, the box stands where the label's time puts it."""
    traj = Trajectory.load(lift_file)
    with open_page(lift_page, {"width": 800, "height": 500}, "paused") as page:
        page.js("locoman.seek(locoman.duration - 0.3); locoman.play()")
        samples = []
        for _ in range(30):
            samples.append(page.js(f"[{LABEL}, locoman.drawn, locoman.time]"))
        # pause in the same evaluation that sees the wrap: a slow host cannot play on past it
        page.page.wait_for_function(
            "locoman.time > 0.05 && locoman.time < 1.0 ? (locoman.pause(), true) : false",
            timeout=30000,
        )
        for _ in range(10):
            samples.append(page.js(f"[{LABEL}, locoman.drawn, locoman.time]"))
        label, box = page.js(LABEL), page.js(BOX)
        assert page.errors == []
    for text, drawn, t in samples:
        assert _label_time(text) == pytest.approx(drawn, abs=0.0051), (text, drawn, t)
    wrapped = [t for _, _, t in samples if t < 1.0]
    assert wrapped, "the playback never wrapped"
    t_label = _label_time(label)
    assert t_label < 1.0
    assert np.linalg.norm(np.array(box) - _box_at(traj, t_label)) < _box_tolerance(traj)


def test_label_and_pose_at_the_end(lift_page, lift_file):
    """Seeking to the end, and playing into the end with loop off, both show t = T and the
    box at its final pose; the page stops there."""
    traj = Trajectory.load(lift_file)
    end = float(traj.t[-1])
    final = np.asarray(traj.object_pose[-1])[:3]
    with open_page(lift_page, {"width": 800, "height": 500}, "paused") as page:
        page.js("locoman.seek(locoman.duration)")
        at_end = page.js(LABEL), page.js(BOX)
        page.js("document.getElementById('lm-loop').checked = false")
        page.js("locoman.seek(locoman.duration - 0.2); locoman.play()")
        page.page.wait_for_function("!locoman.playing", timeout=30000)
        played = page.js(LABEL), page.js(BOX), page.js("locoman.time")
        assert page.errors == []
    for label, box in (at_end, played[:2]):
        assert _label_time(label) == pytest.approx(end, abs=0.0051), label
        assert np.linalg.norm(np.array(box) - final) < 1e-6
    assert played[2] == pytest.approx(end, abs=1e-9)
