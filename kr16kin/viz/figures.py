"""The demo's matplotlib figures, after the paper's Figs. 6-9 (Section 7).

* :func:`fig_joint_angles` (Fig. 6): each joint against time, one curve per branch
  (interpolated), the accuracy points as dots, BA's points as crosses and the ADAMS-like
  reference as a red line.
* :func:`fig_flange_xyz` (Fig. 7): flange x, y, z against time for each branch, with the
  desired path's coordinates at the accuracy points.
* :func:`fig_deviation` (Fig. 8): distance of the flange to the desired path, per branch.
* :func:`fig_torques` (Fig. 9): joint torques per branch with the effort limits.

All take plain arrays (SI units in, degrees / millimetres on the axes) and write a PNG;
they use the non-interactive Agg backend and close their figures.
"""

from __future__ import annotations

from pathlib import Path as FilePath
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["fig_joint_angles", "fig_flange_xyz", "fig_deviation", "fig_torques"]


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _colors(n: int) -> list[Any]:
    plt = _plt()
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(n)]


def _save(fig: Any, path: str | FilePath) -> FilePath:
    p = FilePath(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=80)
    _plt().close(fig)
    return p


def fig_joint_angles(path: str | FilePath, series: Mapping[str, tuple[NDArray, NDArray]],
                     knots: Mapping[str, tuple[NDArray, NDArray]] | None = None,
                     bees: Mapping[str, tuple[NDArray, NDArray]] | None = None,
                     reference: tuple[NDArray, NDArray] | None = None, title: str = "") -> FilePath:
    """Fig. 6: joint angles [deg] against time [s]; ``series[label] = (t (M,), q (M, 6))``."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=False)
    cols = dict(zip(series, _colors(len(series))))
    for j, ax in enumerate(axes.flat):
        for lab, (t, q) in series.items():
            ax.plot(t, np.degrees(q[:, j]), color=cols[lab], lw=1.2, label=lab if j == 0 else None)
        for lab, (t, q) in (knots or {}).items():
            ax.plot(t, np.degrees(q[:, j]), "o", ms=3, color=cols.get(lab, "k"))
        for lab, (t, q) in (bees or {}).items():
            ax.plot(t, np.degrees(q[:, j]), "x", ms=5, color=cols.get(lab, "b"),
                    label="BA" if j == 0 and lab == next(iter(bees)) else None)
        if reference is not None:
            ax.plot(reference[0], np.degrees(reference[1][:, j]), "r--", lw=1.5,
                    label="reference (continuation)" if j == 0 else None)
        ax.set_title(f"A{j + 1}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("angle [deg]")
        ax.grid(alpha=0.3)
    fig.legend(loc="lower center", ncol=5, fontsize=8)
    fig.suptitle(title or "Joint angles by branch (Fig. 6)")
    fig.subplots_adjust(left=0.06, right=0.98, top=0.9, bottom=0.17, wspace=0.3, hspace=0.4)
    return _save(fig, path)


def fig_flange_xyz(path: str | FilePath, series: Mapping[str, tuple[NDArray, NDArray]],
                   desired: tuple[NDArray, NDArray], title: str = "") -> FilePath:
    """Fig. 7: flange x, y, z [mm] against time; ``series[label] = (t, tcp (M, 3))``,
    ``desired = (t_k (P,), p_k (P, 3))`` the accuracy points."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    cols = dict(zip(series, _colors(len(series))))
    for j, ax in enumerate(axes):
        for lab, (t, p) in series.items():
            ax.plot(t, 1000 * p[:, j], color=cols[lab], lw=1.0, label=lab if j == 0 else None)
        ax.plot(desired[0], 1000 * desired[1][:, j], "ko", ms=4, label="accuracy points" if j == 0 else None)
        ax.set_title("xyz"[j])
        ax.set_xlabel("t [s]")
        ax.set_ylabel(f"{'xyz'[j]} [mm]")
        ax.grid(alpha=0.3)
    fig.legend(loc="lower center", ncol=5, fontsize=8)
    fig.suptitle(title or "Flange position against the path (Fig. 7)")
    fig.subplots_adjust(left=0.06, right=0.98, top=0.85, bottom=0.3, wspace=0.3)
    return _save(fig, path)


def fig_deviation(path: str | FilePath, series: Mapping[str, tuple[NDArray, NDArray]], title: str = "") -> FilePath:
    """Fig. 8: distance [mm] of the flange to the desired path; ``series[label] = (t, d (M,))``."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for (lab, (t, d)), c in zip(series.items(), _colors(len(series))):
        ax.semilogy(t, np.maximum(1000 * d, 1e-9), color=c, lw=1.0, label=lab)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("deviation from the path [mm]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncol=2)
    ax.set_title(title or "Path deviation (Fig. 8)")
    fig.subplots_adjust(left=0.1, right=0.97, top=0.92, bottom=0.12)
    return _save(fig, path)


def fig_torques(path: str | FilePath, series: Mapping[str, tuple[NDArray, NDArray]],
                effort_limits: Sequence[float], title: str = "") -> FilePath:
    """Fig. 9: joint torques [N m] against time; ``series[label] = (t, tau (M, 6))``."""
    plt = _plt()
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    cols = dict(zip(series, _colors(len(series))))
    for j, ax in enumerate(axes.flat):
        for lab, (t, tau) in series.items():
            ax.plot(t, tau[:, j], color=cols[lab], lw=1.0, label=lab if j == 0 else None)
        lim = float(effort_limits[j])
        ax.axhline(lim, color="grey", ls=":", lw=1)
        ax.axhline(-lim, color="grey", ls=":", lw=1)
        ax.set_title(f"A{j + 1} (limit {lim:.0f} N m)")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("torque [N m]")
        ax.grid(alpha=0.3)
    fig.legend(loc="lower center", ncol=5, fontsize=8)
    fig.suptitle(title or "Joint torques by branch (Fig. 9)")
    fig.subplots_adjust(left=0.06, right=0.98, top=0.9, bottom=0.17, wspace=0.3, hspace=0.4)
    return _save(fig, path)
