"""Contact checks: contact points, sticking (relative pose fixed per stage), contact on
the partner's surface and patch, free interfaces unloaded, and the contact wrench cone
of every contact's own patch — soles, the box bottom and the palms alike: friction cone
with a unilateral normal force, centre of pressure inside the patch and torsion within
``common.contact_rules.torsion_limit``.

Partner frame P of a contact: z is P's outward normal, pointing from the partner into
the active body; the wrench w_k is the one exerted ON the active body at its contact
point, so the normal force is f_n = z_P · f ≥ 0 and the cone is |f − f_n z_P| ≤ μ f_n
with μ = the partner interface's ``friction``.

A ``slide`` contact obeys Coulomb's sliding friction instead of the static cone
(``sliding_friction``): its tangential force is −μ f_n v̂_t, v_t its slip measured from
the file's own knots (``common.sliding``, the rule problem (10) imposes).
"""

from __future__ import annotations

import numpy as np

from locoman.common.contact_rules import torsion_limit
from locoman.common.geometry import face_frame, passive_patch
from locoman.common.sliding import offset, sliding_residual, slip_velocity
from locoman.workers.validate.kinematics import Scene
from locoman.workers.validate.report import Recorder


def _angle(R: np.ndarray) -> float:
    """Rotation angle [rad] of a rotation matrix (robust near 0 and π)."""
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    return float(np.arctan2(np.linalg.norm(w), 0.5 * (np.trace(R) - 1.0)))


def _opposed_angle(za: np.ndarray, zp: np.ndarray) -> float:
    """Angle [rad] between za and −zp (0 when the normals are exactly opposed)."""
    return float(np.arctan2(np.linalg.norm(np.cross(za, -zp)), float(za @ -zp)))


def _contacts(mode):
    return [(st.interface, st.partner, st.type) for st in mode.states if not st.free]


def check_contact_geometry(s: Scene, rec: Recorder) -> None:
    """Per stage k, over its knots: every contact of c_k has its frame on the partner's
    plane, normals opposed, origin inside the partner patch; a ``stick`` contact keeps
    its pose relative to the partner (a kept contact shares the transition knot, so it
    stays fixed across it). c_K's contacts hold at the last knot."""
    traj = s.traj
    spans = [(k, s.traj.stage_knots(k)) for k in range(traj.n_stages)]
    spans.append((traj.n_stages, range(traj.n_intervals, traj.n_intervals + 1)))
    for k, knots in spans:
        for name, partner, ctype in _contacts(s.modes[k]):
            hx, hy = passive_patch(s.scenario, s.scenario.interface(partner))
            ref = None
            for i in knots:
                pa, Ra = s.interface_frame(name, i)
                pp, Rp = s.interface_frame(partner, i)
                d, Rrel = Rp.T @ (pa - pp), Rp.T @ Ra
                where = f"knot {i}, {name} on {partner}"
                rec.add("contact_surface", abs(d[2]), where)
                rec.add("contact_normal", _opposed_angle(Ra[:, 2], Rp[:, 2]), where)
                rec.add("contact_patch", max(abs(d[0]) - hx, abs(d[1]) - hy, 0.0), where)
                if ctype != "stick" or k == traj.n_stages:
                    continue
                if ref is None:
                    ref = (d, Rrel)
                    continue
                rec.add("sticking_position", np.max(np.abs(d - ref[0])), where)
                rec.add("sticking_rotation", _angle(ref[1].T @ Rrel), where)
    for check in ("contact_surface", "contact_normal", "contact_patch"):
        rec.touch(check)
    rec.touch("sticking_position")
    rec.touch("sticking_rotation")


def own_patch(s: Scene, name: str) -> tuple[float, float] | None:
    """Half extents [m] of interface ``name``'s own patch (scenario ``patch``, or the box face)."""
    iface = s.scenario.interface(name)
    if iface.patch is not None:
        return iface.patch
    if iface.body == "object" and iface.face is not None:
        return face_frame(iface.face, np.asarray(s.scenario.box.size) / 2)[2]
    return None


def check_wrenches(s: Scene, rec: Recorder, force_floor: float) -> None:
    """Per interval i, mode c_{k(i)}: free interfaces carry no wrench; in-contact ones
    sit at their frame origin, push (f_n ≥ 0), stay in the friction cone and keep the
    centre of pressure inside, and the torsion within, their own patch (a palm on the
    box as a sole on the floor). CoP and torsion excesses are divided by
    max(f_n, ``force_floor`` [N]): metres of CoP outside the patch, and [N·m/N]."""
    traj = s.traj
    for check in (
        "free_wrench",
        "contact_point",
        "normal_force",
        "friction_cone",
        "center_of_pressure",
        "torsion",
    ):
        rec.touch(check)
    for i in range(traj.n_intervals):
        mode = s.modes[int(traj.mode_index[i])]
        for st in mode.states:
            w, p = s.wrench(i, st.interface), s.point(i, st.interface)
            check_contact_wrench(s, rec, st, w, p, i, f"interval {i}, {st.interface}", force_floor)


def check_contact_wrench(s, rec, st, w, point, i: int, where: str, force_floor: float) -> None:
    """One interface's wrench ``w`` at ``point`` with its state ``st`` and the frames of
    knot i: unloaded if free, else at the frame origin and inside the contact wrench
    cone of its own patch (the checks of ``check_wrenches``)."""
    name, sc = st.interface, s.scenario
    if st.free:
        rec.add("free_wrench", np.max(np.abs(w)), where)
        return
    where += f" on {st.partner}"
    pa, Ra = s.interface_frame(name, i)
    rec.add("contact_point", np.max(np.abs(point - pa)), where)
    zp = s.interface_frame(st.partner, i)[1][:, 2]
    f = w[:3]
    fn = float(zp @ f)
    ft = float(np.linalg.norm(f - fn * zp))
    mu = sc.interface(st.partner).friction
    rec.add("normal_force", max(-fn, 0.0), where)
    rec.add("friction_cone", max(ft - mu * fn, 0.0), where)
    patch = own_patch(s, name)
    if patch is None:
        return
    tau = Ra.T @ w[3:]  # moment in the own frame; CoP d = (τ_y, −τ_x)/f_n
    excess = max(abs(tau[1]) - patch[0] * fn, abs(tau[0]) - patch[1] * fn, 0.0)
    rec.add("center_of_pressure", excess / max(fn, force_floor), where)
    over = max(abs(tau[2]) - torsion_limit(patch, mu, max(fn, 0.0)), 0.0)
    rec.add("torsion", over / max(fn, force_floor), where)


def check_sliding(s: Scene, rec: Recorder) -> None:
    """Per interval i, every ``slide`` contact of c_{k(i)}: the tangential force of w_i is
    Coulomb's sliding friction −μ f_n v_t/√(‖v_t‖² + ε²) for the slip v_t from knot i to
    i + 1 (``common.sliding``): residual ‖f_t − f_t*‖ [N]. Static friction while slipping
    (a smaller magnitude) or friction along the slip fails it."""
    traj = s.traj
    rec.touch("sliding_friction")
    for i in range(traj.n_intervals):
        for st in s.modes[int(traj.mode_index[i])].states:
            if st.free or st.type != "slide":
                continue
            ends = [s.interface_frame(st.interface, j) for j in (i, i + 1)]
            parts = [s.interface_frame(st.partner, j) for j in (i, i + 1)]
            d = [offset(a[0], *p) for a, p in zip(ends, parts, strict=True)]
            v = slip_velocity(d[0], d[1], float(traj.dt[i]))
            where = (
                f"interval {i}, {st.interface} on {st.partner} (slip {np.linalg.norm(v):.3g} m/s)"
            )
            sliding_at(s, rec, st, s.wrench(i, st.interface), parts[0][1], v, where)


def sliding_at(s: Scene, rec: Recorder, st, w, Rp, v, where: str) -> None:
    """One ``sliding_friction`` residual: ``w``'s force against Coulomb's sliding friction
    for slip ``v`` [m/s] on partner rotation ``Rp`` (v = 0 at rest: f_t must vanish)."""
    mu = s.scenario.interface(st.partner).friction
    res = sliding_residual(np.asarray(w[:3]), Rp, mu, np.asarray(v, dtype=float))
    rec.add("sliding_friction", float(np.linalg.norm(res)), where)
