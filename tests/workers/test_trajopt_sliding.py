"""Problem (10)'s sliding contacts (``table_push``: box_bottom may slide on the tabletop):
the contacts piece's ``slide`` rows are Coulomb's sliding friction of ``common.sliding``
for the slip between the interval's knots, a ``slide`` stage switches them on with the
geometry at every knot and without the static cone's friction row, a resting slide
contact of c_K carries no friction, and scenes without ``slide`` build the piece as before.
Built on the SX pieces and the row layout only (no derivatives, no IPOPT)."""

from __future__ import annotations

import numpy as np
import pytest

from locoman.common.initial_state import initial_configuration
from locoman.common.scenario_files import load_scenario
from locoman.common.sliding import SLIP_EPS
from locoman.workers.trajopt.constants import WRENCH_SCALE
from locoman.workers.trajopt.pieces import MODULES, Pieces, SequenceBounds
from locoman.workers.trajopt.pieces.base import INF
from locoman.workers.trajopt.pieces.contacts import contacts

FEET = "left_foot=floor:stick,right_foot=floor:stick"
FREE = f"left_hand=free,right_hand=free,{FEET}"
PALMS = f"left_hand=box_back:stick,right_hand=box_back:stick,{FEET}"
#: table_push: the palms come to the box's near face and push it, the box slides on the
#: top, stops (slide → stick on the same partner) and the palms let go
PUSH = [
    f"{FREE},box_bottom=tabletop:stick",
    f"{PALMS},box_bottom=tabletop:slide",
    f"{PALMS},box_bottom=tabletop:stick",
    f"{FREE},box_bottom=tabletop:stick",
]
LEFT = f"left_hand=box_back:stick,right_hand=free,{FEET}"
RIGHT = f"left_hand=free,right_hand=box_back:stick,{FEET}"
#: the push the search finds on table_push: the left palm slides the box, the right joins
#: as it stops (slide → stick), then the left lets go. (``PUSH`` itself, both palms from
#: the start, stalls in phase 1 since the box's momentum balance is exact.)
FOUND_PUSH = [
    PUSH[0],
    f"{LEFT},box_bottom=tabletop:slide",
    f"{PALMS},box_bottom=tabletop:stick",
    f"{RIGHT},box_bottom=tabletop:stick",
]


@pytest.fixture(scope="module")
def push():
    return load_scenario("table_push")


def _bounded(sb, piece, m, block):
    r = sb.rows(piece, m, block)
    return np.isfinite(sb.lbg[r]) | np.isfinite(sb.ubg[r])


def test_slide_rows_are_coulomb_sliding_friction(push):
    """With the box moved by dp over dt on the top, the ``slide`` block of (box_bottom,
    tabletop) is f_t + μ f_n v/√(‖v‖² + ε²) with v = dp_xy/dt, its ``tangent`` block f_t."""
    pcs = Pieces(push)
    pc = contacts(pcs)
    assert pc.vars == ("xa", "xb", "u", "dt")
    c = pcs.combos.index(("box_bottom", "tabletop"))
    q, pose = initial_configuration(push)
    ref = np.concatenate([q, pose])
    xa, xb, u = np.zeros(pcs.nx), np.zeros(pcs.nx), np.zeros(pcs.nu)
    dp, dt = np.array([0.012, -0.004, 0.0]), 0.05
    xb[pcs.xs("dobj").start : pcs.xs("dobj").start + 3] = dp
    f = np.array([-3.0, 1.0, 9.81])
    k = pcs.active.index("box_bottom")
    u[pcs.us("w", k)] = np.concatenate([f, np.zeros(3)]) / WRENCH_SCALE
    g = np.asarray(pc.fn(xa, xb, u, dt, ref, ref, pcs.global_params(push))).ravel()
    mu = push.interface("tabletop").friction
    v = dp[:2] / dt
    expect = f[:2] + mu * f[2] * v / np.sqrt(v @ v + SLIP_EPS**2)
    a, n = pc.rows[f"slide:{c}"]
    np.testing.assert_allclose(g[a : a + n], expect, atol=1e-9)
    a, n = pc.rows[f"tangent:{c}"]
    np.testing.assert_allclose(g[a : a + n], f[:2], atol=1e-9)
    assert f"slide:{pcs.combos.index(('left_hand', 'box_back'))}" not in pc.rows  # stick only


def test_scenes_without_slide_build_the_contacts_piece_as_before():
    """Scenario 1 allows no slide: its contacts piece has no sliding blocks and no dt
    argument, so its rows (and its compiled functions' cache keys) are unchanged."""
    pc = contacts(Pieces(load_scenario("scenario1")))
    assert pc.vars == ("xa", "xb", "u")
    assert not [b for b in pc.rows if b.startswith(("slide:", "tangent:"))]


def _bounds(sc, modes):
    from tests.workers.test_trajopt_pieces import KNOTS, layout_case

    case = layout_case(sc.name, modes)
    sb = SequenceBounds(case.tr, case.sc, case.prefix, case.ws)
    for m in MODULES:
        m.bounds(sb)
    return sb, KNOTS


def test_slide_stage_rows(push):
    """Stage 1 slides: its intervals have the sliding rows as equalities, the wrench cone
    without the friction row, the geometry at every knot and no sticking rows; the sticking
    stages 0 and 2 keep the pose (stage 2 after the slide → stick switch from its first
    knot on, where the geometry holds) and the full cone."""
    sb, n = _bounds(push, PUSH)
    c = sb.pcs.combos.index(("box_bottom", "tabletop"))
    for i in range(sb.N):
        k = i // n
        slide, stick = (
            _bounded(sb, "contacts", i, f"slide:{c}"),
            _bounded(sb, "contacts", i, f"stick:{c}"),
        )
        wrench, geom = (
            _bounded(sb, "contacts", i, f"wrench:{c}"),
            _bounded(sb, "contacts", i, f"geom:{c}"),
        )
        if k == 1:
            r = sb.rows("contacts", i, f"slide:{c}")
            assert slide.all() and (sb.lbg[r] == 0).all() and (sb.ubg[r] == 0).all()
            assert not stick.any() and geom.all()
            assert list(wrench) == [False] + [True] * 7
        else:
            # over the last interval the placed box rests: the integration rows keep it
            assert not slide.any() and stick.all() == (i < sb.N - 1) and wrench.all()
            assert geom.all() == (i == 2 * n), i  # new at the slide → stick switch only
        assert not _bounded(sb, "contacts", i, f"tangent:{c}").any()
    assert not _bounded(sb, "contacts_hold", 0, f"tangent:{c}").any()


def test_a_slide_released_at_the_end_of_its_stage_touches_there(push):
    """A slide released at q_2 (the palms' push ends with a lift attempt) keeps the
    geometry at knot 2n: it slides on the top up to the switch."""
    lifted = PUSH[2].replace("box_bottom=tabletop:stick", "box_bottom=free")
    sb, n = _bounds(push, [*PUSH[:2], lifted, PUSH[3]])
    c = sb.pcs.combos.index(("box_bottom", "tabletop"))
    assert _bounded(sb, "contacts", 2 * n, f"geom:{c}").all()
    assert not _bounded(sb, "contacts", 2 * n + 1, f"geom:{c}").any()


def test_a_resting_slide_contact_of_c_K_carries_no_friction(push):
    """A goal mode in which the box may slide holds it without friction: the hold's
    tangential force rows = 0 and its cone's friction row off."""
    sb, _ = _bounds(push, [PUSH[0], PUSH[1], PUSH[1].replace(PALMS, FREE)])
    c = sb.pcs.combos.index(("box_bottom", "tabletop"))
    r = sb.rows("contacts_hold", 0, f"tangent:{c}")
    assert (sb.lbg[r] == 0).all() and (sb.ubg[r] == 0).all()
    assert list(_bounded(sb, "contacts_hold", 0, f"wrench:{c}")) == [False] + [True] * 7
    assert sb.ubg[sb.rows("contacts_hold", 0, f"wrench:{c}")][1:].tolist() == [INF] * 7


@pytest.fixture(scope="module")
def pushed(push):
    """The push the search finds, solved by problem (10) with real IPOPT (the monotone
    ``ipopt`` solver)."""
    from dataclasses import replace

    from locoman.common.modes import Prefix
    from locoman.workers.trajopt import solve_sequence

    sc = replace(push, trajopt=replace(push.trajopt, nlp_solver="ipopt"))
    return sc, solve_sequence(sc, Prefix.parse(";".join(FOUND_PUSH), sc))


@pytest.mark.slow
def test_the_push_slides_the_box_under_coulomb_friction(pushed):
    """The solved push validates; the box slides more than 5 cm in stage 1 with its friction
    at μ f_n against the slip wherever it slips faster than 0.1 m/s, and stops in stage 2.
    The same file with that friction turned along the slip is refused by sliding_friction."""
    from locoman.workers.validate import validate

    sc, r = pushed
    assert r.validated, (r.status, r.failures)
    traj = r.trajectory
    k, n = traj.interfaces.index("box_bottom"), sc.trajopt.knots_per_stage
    x = traj.object_pose[:, 0]
    assert x[2 * n] - x[n] > 0.05 and abs(x[-1] - x[2 * n]) < 1e-6
    mu = sc.interface("tabletop").friction
    slips = 0
    for i in range(n, 2 * n):
        v = (traj.object_pose[i + 1, :2] - traj.object_pose[i, :2]) / traj.dt[i]
        f = traj.wrenches[i, k, :3]
        if np.linalg.norm(v) > 0.1:
            slips += 1
            assert np.linalg.norm(f[:2]) == pytest.approx(mu * f[2], rel=0.01)
            assert f[:2] @ v < -0.99 * np.linalg.norm(f[:2]) * np.linalg.norm(v)
    assert slips >= 3
    W = np.array(traj.wrenches)
    W[n : 2 * n, k, :2] *= -1.0
    bad = validate(traj.replace(wrenches=W), sc)
    assert "sliding_friction" in bad.failed_checks
