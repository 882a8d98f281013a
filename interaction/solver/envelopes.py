"""Whole-deck envelopes of a linear moving-load passage, and the deck twist.

What :func:`interaction.solver.moving_load.moving_load_passage` returns: at every rail station of
every rail the extremes of the vertical deflection (dynamic and crawling), the largest
filtered deck acceleration, the deck twist over a base length between the two rails, the
extremes of every stress output, where and when each occurs, and the reduction to the
whole-deck maxima a code check needs (:meth:`Envelopes.deck_maxima`).

Twist (EN 1990:2002/A1:2005 A2.4.4.2.2): the change of the cross-level ``u`` over a base of
3 m, ``t(x) = u(x + 3 m) - u(x)``, with the cross-level that of a track of gauge ``s``
(1.435 m): ``u = (w_0 - w_1) s / b`` from the deflections ``w_0, w_1`` of the two modelled
rails, ``b`` apart.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .residual import stencil_weights

__all__ = ["Envelopes", "Governing", "twist_operator"]


@dataclass(frozen=True)
class Governing:
    """One whole-deck maximum and where it occurs.

    Attributes
    ----------
    value : float
        The maximum (unit of the quantity).
    rail : int
        Rail index (-1: a quantity between the rails, or a stress output).
    station : int
        Station index on that rail (the twist: its base's first station; a stress: the
        output's index).
    x : float
        Station position, m (nan for a stress output).
    t : float
        Time of the maximum, s (t = 0: the leading axle at the bridge entrance); nan for a
        crawling (static) quantity.
    name : str
        What it is (``"disp"``, ``"stress:<name>"``, ...).
    """

    value: float
    rail: int
    station: int
    x: float
    t: float
    name: str = ""


def twist_operator(x, base=3.0):
    """Stations and interpolation stencils of the twist over ``base`` along stations ``x``.

    ``t_i = sum_p w[i, p] u[j0[i] + p] - u[i]`` for the stations ``x_i`` with
    ``x_i + base <= x[-1]``: the cross-level at ``x_i + base`` read between the stations by
    the local C1 cubic of :func:`interaction.solver.residual.stencil_weights` (exact for quadratics).

    Parameters
    ----------
    x : ndarray, shape (n_pts,)
        Stations, m, increasing (n_pts >= 4).
    base : float
        Base length, m.

    Returns
    -------
    idx : ndarray of int, shape (n_tw,)
        Stations where a base starts.
    j0 : ndarray of int, shape (n_tw,)
    w : ndarray, shape (n_tw, 4)

    Examples
    --------
    >>> x = np.linspace(0.0, 30.0, 31)
    >>> idx, j0, w = twist_operator(x, 3.0)
    >>> u = 0.01 * x**2
    >>> t = (w * u[j0[:, None] + np.arange(4)]).sum(1) - u[idx]
    >>> round(float(t[0]), 12), idx.size        # u(3) - u(0) of a quadratic, exactly
    (0.09, 28)
    """
    x = np.ascontiguousarray(x, dtype=float)
    idx = np.flatnonzero(x + base <= x[-1] * (1 + 1e-12))
    j0, w = stencil_weights(x, np.minimum(x[idx] + base, x[-1]))
    return idx, j0, w


@dataclass
class Envelopes:
    """Envelopes of one passage of constant axle loads, over the whole deck.

    Deflections are vertical, + up (the loads push down: the governing deflection is
    ``disp_min``), m; accelerations m/s²; stresses Pa; times s from the leading axle's entry.

    Attributes
    ----------
    speed : float
        m/s.
    x : ndarray, shape (n_rails, n_pts)
        Rail stations, m.
    disp_max, disp_min : ndarray, shape (n_rails, n_pts)
        Extremes of the dynamic deflection (with the static correction when the bridge has it).
    disp_max_t, disp_min_t : ndarray, shape (n_rails, n_pts)
        Their times.
    stat_max, stat_min : ndarray, shape (n_rails, n_pts)
        Extremes of the crawling (static) deflection of the same train.
    acc_max, acc_max_t : ndarray, shape (n_rails, n_pts)
        Largest |acceleration| of the modes up to ``cutoff_hz`` and its time.
    twist_x : ndarray, shape (n_tw,)
        Start of each twist base on rail 0's stations, m (empty: fewer than two rails).
    twist_max, twist_max_t : ndarray, shape (n_tw,)
        Largest |twist| over the base (m per base, at the track gauge) and its time.
    stress_names : list of str
    stress_max, stress_min, stress_max_t, stress_min_t : ndarray, shape (n_s,)
    stress_stat_max, stress_stat_min : ndarray, shape (n_s,)
        The crawling stresses' extremes.
    t : ndarray, shape (n_t,)
        Time steps, s.
    obs_disp, obs_acc : ndarray, shape (n_t, n_obs)
        Histories of the observation outputs (deflection with the static correction;
        acceleration of all the modes, unfiltered, as :func:`interaction.solver.simulate` gives it).
    obs_stat : ndarray, shape (n_t, n_obs)
        Crawling deflection of the observation outputs at the same train positions.
    stress, stress_stat : ndarray, shape (n_t, n_s)
        Stress histories, dynamic and crawling, Pa.
    cutoff_hz : float
        Content limit of the acceleration, Hz.
    meta : dict
        Settings (dt, n_steps, modes, gauge, rail spacing, twist base, dtype), timings; from
        :func:`interaction.solver.moving_load_passage` also ``mode_peaks`` (2, n_modes): each
        mode's largest ``|q - p / w**2|`` (its dynamic increment) and ``|q''|`` over the passage.
    """

    speed: float
    x: np.ndarray
    disp_max: np.ndarray
    disp_min: np.ndarray
    disp_max_t: np.ndarray
    disp_min_t: np.ndarray
    stat_max: np.ndarray
    stat_min: np.ndarray
    acc_max: np.ndarray
    acc_max_t: np.ndarray
    twist_x: np.ndarray
    twist_max: np.ndarray
    twist_max_t: np.ndarray
    stress_names: list
    stress_max: np.ndarray
    stress_min: np.ndarray
    stress_max_t: np.ndarray
    stress_min_t: np.ndarray
    stress_stat_max: np.ndarray
    stress_stat_min: np.ndarray
    t: np.ndarray
    obs_disp: np.ndarray
    obs_acc: np.ndarray
    obs_stat: np.ndarray
    stress: np.ndarray
    stress_stat: np.ndarray
    cutoff_hz: float
    meta: dict = field(default_factory=dict)

    def phi_dyn(self):
        """``phi'_dyn = max|y_dyn| / max|y_stat| - 1`` at every station and stress output.

        Returns
        -------
        disp : ndarray, shape (n_rails, n_pts)
            nan where the crawling deflection is 0 (supports).
        stress : ndarray, shape (n_s,)
        """
        def ratio(dmax, dmin, smax, smin):
            dyn = np.maximum(np.abs(dmax), np.abs(dmin))
            st = np.maximum(np.abs(smax), np.abs(smin))
            with np.errstate(divide="ignore", invalid="ignore"):
                return np.where(st > 0, dyn / st - 1.0, np.nan)
        return (ratio(self.disp_max, self.disp_min, self.stat_max, self.stat_min),
                ratio(self.stress_max, self.stress_min, self.stress_stat_max, self.stress_stat_min))

    def deck_maxima(self, min_static=0.1) -> dict:
        """The whole-deck maxima with their governing locations.

        Parameters
        ----------
        min_static : float
            ``phi_dyn_max`` considers the stations whose crawling deflection is at least this
            fraction of the deck's largest (near a support both deflections vanish and their
            ratio means nothing); every stress output counts.

        Returns
        -------
        dict of str -> Governing
            ``deck_acc_max`` (m/s²), ``deflection_max`` (max |deflection|, m),
            ``twist_max_mm_per_3m`` (mm over the base, at the gauge; absent with one rail),
            ``phi_dyn_max`` (deflection stations and stresses), ``phi_dyn_disp_max``,
            ``phi_dyn_stress_max`` (absent without stress outputs).
        """
        out = {}
        r, j = np.unravel_index(int(np.argmax(self.acc_max)), self.acc_max.shape)
        out["deck_acc_max"] = Governing(float(self.acc_max[r, j]), int(r), int(j),
                                        float(self.x[r, j]), float(self.acc_max_t[r, j]), "acc")
        up = np.abs(self.disp_max) >= np.abs(self.disp_min)
        mag = np.where(up, np.abs(self.disp_max), np.abs(self.disp_min))
        r, j = np.unravel_index(int(np.argmax(mag)), mag.shape)
        tt = self.disp_max_t if up[r, j] else self.disp_min_t
        out["deflection_max"] = Governing(float(mag[r, j]), int(r), int(j), float(self.x[r, j]),
                                          float(tt[r, j]), "disp")
        if self.twist_max.size:
            i = int(np.argmax(self.twist_max))
            base = float(self.meta.get("twist_base", 3.0))
            out["twist_max_mm_per_3m"] = Governing(float(self.twist_max[i]) * 1e3 * 3.0 / base, -1,
                                                   int(self.meta["twist_idx"][i]),
                                                   float(self.twist_x[i]),
                                                   float(self.twist_max_t[i]), "twist")
        pd, ps = self.phi_dyn()
        st = np.maximum(np.abs(self.stat_max), np.abs(self.stat_min))
        pd = np.where(st >= min_static * st.max(), pd, np.nan)
        cands = []
        if np.isfinite(pd).any():
            r, j = np.unravel_index(int(np.nanargmax(pd)), pd.shape)
            g = Governing(float(pd[r, j]), int(r), int(j), float(self.x[r, j]), float("nan"),
                          "phi_dyn:disp")
            out["phi_dyn_disp_max"] = g
            cands.append(g)
        if np.isfinite(ps).any():
            i = int(np.nanargmax(ps))
            g = Governing(float(ps[i]), -1, i, float("nan"), float("nan"),
                          f"phi_dyn:stress:{self.stress_names[i]}")
            out["phi_dyn_stress_max"] = g
            cands.append(g)
        if cands:
            out["phi_dyn_max"] = max(cands, key=lambda g: g.value)
        return out
