"""``locoman plot``: one matplotlib figure of a trajectory.

Four panels over time: the normal and the tangential contact force of every interface
that is in contact at some stage (one trace each, held over its interval), the box's
height and speed, the robot's CoM height; every panel shows the stage bands, named on
top by the interfaces that changed (``viewer.timeline``). Artists carry ids (``gid``)
that an SVG keeps: ``normal:<interface>``, ``tangential:<interface>``, ``box_height``,
``box_speed``, ``com_height``, ``band:c<k>``.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin

from locoman.common.errors import LocomanError
from locoman.common.trajectory import Trajectory
from locoman.viewer import timeline
from locoman.viewer.forces import contact_forces
from locoman.viewer.meshes import full_configuration, trajectory_joint_names
from locoman.viewer.scene import interface_color

SUFFIXES = (".png", ".svg")
BAND_COLORS = ("#cfe0f5", "#e3d5f0")


def com_height(traj: Trajectory) -> np.ndarray:
    """CoM height [m] at every knot (full G1 model, locked joints at 0)."""
    from locoman.common.robot import load_robot

    model = load_robot(()).model
    data = model.createData()
    q = full_configuration(model, traj.q, trajectory_joint_names(traj))
    return np.array([pin.centerOfMass(model, data, qi)[2] for qi in q])


def figure(traj: Trajectory, title: str | None = None):
    """The figure (not shown, not saved): four panels sharing the time axis."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 9), layout="constrained")
    axes = fig.subplots(4, 1, sharex=True)
    t, n = np.asarray(traj.t), traj.n_intervals
    for k, f in enumerate(contact_forces(traj)):
        if not f.ever_in_contact:
            continue
        color = interface_color(k)
        for ax, values, kind in (
            (axes[0], f.normal, "normal"),
            (axes[1], f.tangential, "tangential"),
        ):
            ax.plot(t, np.r_[values, values[-1:]], drawstyle="steps-post", color=color,
                    label=f.interface, gid=f"{kind}:{f.interface}")  # fmt: skip
    axes[0].set_ylabel("normal force [N]")
    axes[1].set_ylabel("tangential force [N]")
    axes[0].legend(loc="upper right", fontsize="small", ncols=3)
    height = np.asarray(traj.object_pose)[:, 2]
    speed = np.linalg.norm(np.asarray(traj.object_twist)[:, :3], axis=1)
    axes[2].plot(t, height, color="#b5651d", label="box height", gid="box_height")
    axes[2].set_ylabel("box height [m]")
    twin = axes[2].twinx()
    twin.plot(t, speed, color="#555", linestyle="--", label="box speed", gid="box_speed")
    twin.set_ylabel("box speed [m/s]")
    axes[2].legend(handles=[*axes[2].get_lines(), *twin.get_lines()], loc="upper left",
                   fontsize="small")  # fmt: skip
    axes[3].plot(t, com_height(traj), color="#2a7", label="CoM height", gid="com_height")
    axes[3].set_ylabel("CoM height [m]")
    axes[3].set_xlabel("t [s]")
    bands = timeline.bands(traj)
    for ax in axes:
        for b in bands[:-1]:
            ax.axvspan(b.start, b.end, color=BAND_COLORS[b.index % 2], alpha=0.6, zorder=0,
                       lw=0, gid=f"band:c{b.index}")  # fmt: skip
        ax.set_xlim(t[0], t[-1])
        ax.grid(True, alpha=0.3)
    for b in bands[:-1]:
        axes[0].text((b.start + b.end) / 2, 1.02, b.label, transform=axes[0].get_xaxis_transform(),
                     ha="center", va="bottom", fontsize="x-small", wrap=True)  # fmt: skip
    final = bands[-1]
    fig.suptitle(f"{title or 'trajectory'}  (ends in {final.label}; N = {n} intervals)",
                 fontsize="medium")  # fmt: skip
    return fig


def write_plot(traj: Trajectory, out: str | os.PathLike, title: str | None = None) -> int:
    """Save the figure to ``out`` (.png or .svg); returns its size in bytes."""
    out = Path(out)
    if out.suffix.lower() not in SUFFIXES:
        raise LocomanError(f"{out}: the plot file must end in .png or .svg")
    fig = figure(traj, title)
    try:
        fig.savefig(out, dpi=110)
    except OSError as exc:
        raise LocomanError(f"{out}: cannot write ({exc.strerror})") from None
    return out.stat().st_size
