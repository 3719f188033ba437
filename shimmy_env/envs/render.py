"""Rendering of ``NLGShimmy-v0``: top view of strut and wheel plus short time traces.

Drawn with matplotlib's Agg canvas (no display needed).  The figure and its static
parts (axes, ticks, labels, reference lines) are drawn once; each frame restores that
background and redraws only the moving artists (blitting), a few milliseconds per
frame, fast enough for :class:`gymnasium.wrappers.RecordVideo`.  The traces are plotted
against time relative to now (the last ``history`` samples) with fixed limits, which is
what lets the background stay static.

The top view is exaggerated (the real motions are micro-radians to centi-radians): the
displayed swivel angle is ``60 deg * tanh(theta / (3 theta_ref))`` and the displayed strut
deflection ``0.8 L_draw * tanh(y / (3 L theta_ref))`` with theta_ref = max(theta_fp, 1e-5),
so the free-play gap (the shaded sector, +-theta_fp) is always visible; the labels give
the true values.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ShimmyRenderer"]

_TH_LIM = 3.0  # trace limit of theta / theta_fp (clipped beyond)


class ShimmyRenderer:
    """Reusable matplotlib figure for the env's ``render()``.

    Parameters
    ----------
    c_max : float
        Upper damper bound [N m s/rad] (trace scale).
    human : bool
        Also show the frame in a matplotlib window.
    width, height : int
        Frame size [px].
    fps : float
        Display rate of the human window.
    window_s : float
        Length of the time traces [s].
    """

    def __init__(self, c_max: float, human: bool = False, width: int = 640, height: int = 360,
                 fps: float = 50.0, window_s: float = 0.5) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import Rectangle, Wedge

        self.c_max = float(c_max)
        self.human = human
        self.fps = fps
        self.window_s = window_s
        dpi = 80
        self.fig = Figure(figsize=(width / dpi, height / dpi), dpi=dpi)
        self.canvas = FigureCanvasAgg(self.fig)
        gs = self.fig.add_gridspec(2, 2, width_ratios=(1.0, 1.4), left=0.03, right=0.97, top=0.88,
                                   bottom=0.13, wspace=0.3, hspace=0.45)
        ax = self.ax_top = self.fig.add_subplot(gs[:, 0])
        ax.set_xlim(-1.2, 1.2)
        ax.set_ylim(-1.75, 0.65)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_title("top view (exaggerated)", fontsize=9)
        ax.axvline(0.0, color="0.85", lw=1, zorder=0)
        ax.annotate("", xy=(1.05, 0.5), xytext=(1.05, 0.0), arrowprops={"arrowstyle": "->", "color": "0.5"})
        ax.text(1.0, 0.55, "V", fontsize=8, color="0.4", ha="right")
        self.gap = Wedge((0, 0), 1.35, 250.0, 290.0, color="tab:orange", alpha=0.18, lw=0, animated=True)
        ax.add_patch(self.gap)
        self.strut, = ax.plot([0, 0], [0.6, 0], color="0.3", lw=6, solid_capstyle="round", animated=True)
        self.arm, = ax.plot([0, 0], [0, -1], color="0.2", lw=3, animated=True)
        self.axis_dot, = ax.plot([0], [0], "o", color="k", ms=6, animated=True)
        self.wheel = Rectangle((-0.12, -1.35), 0.24, 0.7, color="tab:blue", alpha=0.85, animated=True)
        ax.add_patch(self.wheel)
        self.text_top = ax.text(-1.15, -1.7, "", fontsize=8, family="monospace", va="bottom", animated=True)

        self.ax_th = self.fig.add_subplot(gs[0, 1])
        self.ax_th.set_ylabel(r"$\theta/\theta_{fp}$", fontsize=9)
        self.ax_th.tick_params(labelsize=7)
        self.ax_th.set_xlim(-window_s, 0.0)
        self.ax_th.set_ylim(-_TH_LIM, _TH_LIM)
        for v, st in ((1.0, "--"), (-1.0, "--"), (0.25, ":"), (-0.25, ":")):
            self.ax_th.axhline(v, color="tab:orange", ls=st, lw=0.8)
        self.line_th, = self.ax_th.plot([], [], color="tab:blue", lw=1.2, animated=True)
        self.ax_c = self.fig.add_subplot(gs[1, 1])
        self.ax_c.set_ylabel(r"$C_{Sh}$ [N m s/rad]", fontsize=9)
        self.ax_c.set_xlabel("t - now [s]", fontsize=9)
        self.ax_c.tick_params(labelsize=7)
        self.ax_c.set_xlim(-window_s, 0.0)
        self.ax_c.set_ylim(-0.05 * self.c_max, 1.08 * self.c_max)
        self.line_c, = self.ax_c.plot([], [], color="tab:green", lw=1.2, animated=True)
        self.title = self.fig.text(0.5, 0.95, "", fontsize=10, ha="center", va="center", animated=True)
        self._animated = (self.gap, self.strut, self.arm, self.wheel, self.axis_dot, self.text_top,
                          self.line_th, self.line_c, self.title)
        self.canvas.draw()
        self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self._window: Any = None

    def draw_empty(self) -> NDArray[np.uint8]:
        """A frame before the first reset."""
        self.title.set_text("NLGShimmy-v0 (call reset)")
        return self._frame()

    def draw(self, history: Iterable[tuple[float, float, float, float]], theta_fp: float, L: float,
             speed_kmh: float, time_s: float) -> NDArray[np.uint8]:
        """Frame from the recent (t [s], y [m], theta [rad], C_Sh) samples (last = now)."""
        h = np.asarray(list(history), dtype=float).reshape(-1, 4)
        if h.shape[0] == 0:
            return self.draw_empty()
        t, y, th, c = h[:, 0], h[:, 1], h[:, 2], h[:, 3]
        ref = max(theta_fp, 1e-5)
        th_now, y_now, c_now = th[-1], y[-1], c[-1]
        ang = math.radians(60.0) * math.tanh(th_now / (3.0 * ref))
        dy = 0.8 * math.tanh(y_now / (3.0 * L * ref))
        gap_deg = math.degrees(math.radians(60.0) * math.tanh(1.0 / 3.0))
        self.gap.set_center((dy, 0.0))
        self.gap.set_theta1(270.0 - gap_deg)
        self.gap.set_theta2(270.0 + gap_deg)
        self.strut.set_data([0.0, dy], [0.6, 0.0])
        self.axis_dot.set_data([dy], [0.0])
        # trailing wheel: arm from the swivel axis to the axle (length 1), rotated by ang
        ax_x, ax_y = dy + math.sin(ang), -math.cos(ang)
        self.arm.set_data([dy, ax_x], [0.0, ax_y])
        from matplotlib.transforms import Affine2D

        self.wheel.set_xy((ax_x - 0.12, ax_y - 0.35))
        self.wheel.set_transform(Affine2D().rotate_around(ax_x, ax_y, ang) + self.ax_top.transData)
        self.text_top.set_text(f"theta = {th_now:+.2e} rad\ny     = {y_now * 1e3:+.3f} mm\n"
                               f"free play {theta_fp:.1e} rad")
        tr = t - t[-1]
        self.line_th.set_data(tr, np.clip(th / ref, -_TH_LIM, _TH_LIM))
        self.line_c.set_data(tr, c)
        self.title.set_text(f"V = {speed_kmh:6.1f} km/h   C_Sh = {c_now:6.1f} N m s/rad   t = {time_s:6.3f} s")
        frame = self._frame()
        if self.human:
            self._show(frame)
        return frame

    def _frame(self) -> NDArray[np.uint8]:
        self.canvas.restore_region(self._background)
        for a in self._animated:
            self.fig.draw_artist(a)
        buf = np.asarray(self.canvas.buffer_rgba())
        return np.array(buf[:, :, :3])

    def _show(self, frame: NDArray[np.uint8]) -> None:
        import matplotlib.pyplot as plt

        if self._window is None:
            fig = plt.figure("NLGShimmy-v0")
            ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
        else:
            self._window[1].set_data(frame)
        plt.pause(1.0 / self.fps)

    def close(self) -> None:
        """Release the human window, if any."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None
