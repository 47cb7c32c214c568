"""Problem (10)'s box–table rows admit exactly what the validator's exact distance admits."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from locoman.common.geometry import table_box
from locoman.common.robot.primitives import coal_box_distance
from locoman.common.scenario_files import load_scenario


@pytest.fixture(scope="module")
def rows():
    from locoman.workers.trajopt.pieces import Pieces
    from locoman.workers.trajopt.pieces.collision import separation_piece

    sc = load_scenario("scenario1")
    pcs = Pieces(sc)
    return sc, pcs, separation_piece(pcs)


def _best_plane_margin(sc, pcs, piece, pose) -> float:
    """Largest margin t [m] for which some plane (n, b) meets the rows: box rows ≥ t, table
    rows ≥ 0, |n|² ≤ 1 (the NLP asks t = COLLISION_MARGIN > 0; n = 0 always gives t = 0)."""
    ref = np.concatenate([pcs.robot.q_standing, pose])
    plane, t = ca.MX.sym("plane", 4), ca.MX.sym("t")
    x = ca.vertcat(ca.MX.zeros(pcs.xs("plane").start), plane)
    g = piece.fn(x, ref, pcs.global_params(sc))
    box, table = piece.rows["box"], piece.rows["table"]
    nb, nt = box[1], table[1]
    cons = ca.vertcat(
        g[box[0] : box[0] + nb] - t, g[table[0] : table[0] + nt], g[piece.rows["normal"][0]]
    )
    solver = ca.nlpsol(
        "sep",
        "ipopt",
        {"x": ca.vertcat(plane, t), "f": -t, "g": cons},
        {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"},
    )
    c, h = table_box(sc)
    x0 = [-1.0, 0.0, 0.0, c[0] - h[0], 0.0]
    sol = solver(x0=x0, lbg=[0.0] * (nb + nt) + [-np.inf], ubg=[np.inf] * (nb + nt) + [1.0])
    return float(sol["x"][-1])


def _edge_pose(sc, depth: float) -> np.ndarray:
    """Box turned 45° about x (an edge down, along x), that edge crossing the table's front
    top edge and ``depth`` below the top [m] (negative: above it)."""
    c, h = table_box(sc)
    R = pin.utils.rpyToMatrix(np.pi / 4, 0.0, 0.0)
    half = np.asarray(sc.box.size) / 2
    low = np.min((np.array([[sy, sz] for sy in (-1, 1) for sz in (-1, 1)]) * half[1:]) @ R[2, 1:])
    centre = [c[0] - h[0], 0.0, sc.table.top - depth - low]
    return np.concatenate([centre, pin.Quaternion(R).coeffs()])


def test_box_edge_1cm_into_table_edge_is_refused_by_rows_and_validator(rows):
    """A box edge 1 cm into the table's edge: no plane meets the NLP's rows with any margin
    > 0 and the validator's exact distance is −1 cm; 1 cm above, both measure 1 cm."""
    sc, pcs, piece = rows
    c, h = table_box(sc)
    table_pose = np.concatenate([c, [0.0, 0.0, 0.0, 1.0]])
    half = np.asarray(sc.box.size) / 2
    inside, above = _edge_pose(sc, 0.01), _edge_pose(sc, -0.01)
    assert coal_box_distance(inside, half, table_pose, h) == pytest.approx(-0.01, abs=1e-4)
    assert coal_box_distance(above, half, table_pose, h) == pytest.approx(0.01, abs=1e-4)
    from locoman.workers.trajopt.pieces.collision import COLLISION_MARGIN

    assert _best_plane_margin(sc, pcs, piece, inside) < 1e-6 < COLLISION_MARGIN
    assert _best_plane_margin(sc, pcs, piece, above) == pytest.approx(0.01, abs=1e-4)
