"""The linear moving-load passage: constant axle loads, exact modal recursion, whole-deck envelopes.

No vehicle, no contact, no iteration: a train of constant axle loads ``P_k`` (an HSLM-A train,
any ``kind = "axles"`` train, :meth:`Train.moving_forces`) crosses the bridge at constant speed
``V``; each axle puts ``rail_weights[r] P_k`` on rail ``r`` (as :func:`interaction.solver.simulate`
does, :meth:`ModalBridge.track_lines`), so mode ``n`` (mass-normalised) obeys

    q'' + 2 xi w q' + w**2 q = p(t),    p(t) = -sum_k P_k phi_line(x_front(t) + a_k)

with ``phi_line`` the rail-weighted track line (its cubic spline between the stations), stepped
by the exact recursion of :mod:`interaction.solver.moving_load_recursion` for a force cubic
(default) or linear within the step.

Outputs. The crawling (static) response of the full model at the train's positions is formed
in station space: the modal force is a cubic spline in the station values,
``F = S(t) Phi_pts`` with ``S`` the axle loads spread by the spline's cardinal functions, so the
kept modes' static deflection at the stations is ``S K^T`` with ``K = Phi_st diag(w^-2)
Phi_pts^T`` (stations x stations) and the residual flexibility of the truncated modes adds
``S_res G_st^T`` (``S_res`` the loads on the residual stations by their stencils,
:mod:`interaction.solver.residual`): the quasi-static part is exact. The dynamic deflection is that
plus the dynamic increment of the modes, ``y = y_stat + Phi_st (q - p / w**2)`` (the
mode-acceleration method: the residual's modes respond quasi-statically). The deck acceleration
is ``Phi_st q''`` over the modes up to the EN 1990 A2.4.4.2.1 content limit
``max(30 Hz, 1.5 f1, f3)`` (:func:`interaction.solver.content.content_cutoff_hz`): the code sets the
content by the modes considered ("including consideration of associated mode shapes"), and for
a linear modal response the response of mode ``n`` is the part of the acceleration a
mode-by-mode filter passes or stops; the Butterworth filter of
:func:`interaction.study.codes.filter_deck_acceleration` is what a nonlinear history, where the
contact mixes the frequencies, needs instead.

Two passes. The first steps the recursion over the whole passage in blocks of ``block`` steps
(the load spreading and the modal-force GEMM on the loaded stations only, the crawl GEMM)
and keeps the modes' increments and accelerations at the sampled steps; the second forms the
station envelopes from them, a GEMM (steps x modes x stations) per block, each station's
maximum refined between its samples by a parabola (:mod:`interaction.solver.moving_load_peaks`).
Between the passes a station output may leave out the modes whose summed contribution is
within ``mode_tol`` of its own scale (:func:`interaction.solver.moving_load_stations.kept_modes`,
bounded by the modes' peaks over the passage; by default every mode is kept). The GEMMs are
in ``dtype`` (float32 by default: the modal force, the deflection and acceleration envelopes;
the recursion, the observation and stress outputs stay float64).
"""

from __future__ import annotations

import time

import numpy as np
from threadpoolctl import threadpool_limits

from .content import content_cutoff_hz
from .envelopes import Envelopes
from .errors import SimulationInputError
from .modal_bridge import ModalBridge
from .moving_load_peaks import _fold, _history_extremes, _twist_fold
from .moving_load_recursion import (
    FORCES,
    _recur,
    recursion_coefficients,
    step_coefficients,
)
from .moving_load_stations import (
    _gemm_loaded,
    _mode_sets,
    _spread_loads,
    _station_space,
    _twist_setup,
    loaded_ranges,
)
from .trains import Train

__all__ = ["Envelopes", "moving_load_passage", "recursion_coefficients", "step_coefficients"]

# steps per period of the content limit, and the station sampling stride, by the force's
# interpolation in a step (benchmarks/bench_moving_load.py measures both settings)
STEPS_PER_PERIOD = {"linear": 20, "cubic": 10}
STRIDE = {"linear": 2, "cubic": 1}


def moving_load_passage(bridge: ModalBridge, train: Train, speed: float, *, dt=None,
                        t_after=None, rail_weights=None, static_correction=True,
                        cutoff_hz=None, gauge=1.435, rail_spacing=None, twist_base=3.0,
                        dtype=np.float32, block=512, refine=True, stride=None, disp_stride=1,
                        force="cubic", mode_tol=0.0, blas_threads=1) -> Envelopes:
    """One passage of constant axle loads by the exact linear modal recursion, whole-deck envelopes.

    See the module docstring for the equations. t = 0: the leading axle at the bridge entrance
    (the bridge at rest); the run ends ``t_after`` after the last axle has left.

    Parameters
    ----------
    bridge : ModalBridge
    train : Train
        Moving constant forces only (``kind = "axles"`` or ``"hslm_a"``; no vehicles).
    speed : float
        m/s, > 0.
    dt : float, optional
        Time step of the recursion, s; default ``1 / (N f_c)``, ``f_c`` the acceleration
        content limit (or the highest mode, if lower), N = 10 steps per period for the cubic
        force, 20 for the linear one (the force's interpolation, not the sampling, limits the
        step; see ``stride`` and ``force``).
    t_after : float, optional
        Free vibration after the last axle leaves, s; default ``2 / f1`` (as ``simulate``).
    rail_weights : array (n_rails,), optional
        Share of every axle load on each rail; default equal shares.
    static_correction : bool
        Add the residual flexibility of the truncated modes (when the bridge has it).
    cutoff_hz : float, optional
        Acceleration content limit; default :func:`interaction.solver.content.content_cutoff_hz`.
    gauge : float
        Track gauge ``s`` the cross-level is scaled to, m (EN 1990 A2.4.4.2.2).
    rail_spacing : float, optional
        Transverse distance of the two modelled rails, m; default ``bridge.meta["rail_spacing"]``
        (the modes file records the rails' transverse positions), else the gauge.
    twist_base : float
        Base length of the twist, m.
    dtype : numpy dtype
        Of the station GEMMs (float32: rounding ~1e-5 of the envelopes, measured in
        ``benchmarks/bench_moving_load.py``; float64 for reference runs).
    block : int
        Time steps per GEMM block.
    refine : bool
        Refine every station's (and stress output's) maximum between its samples by the
        parabola through the sample and its two neighbours
        (:func:`interaction.solver.moving_load_peaks._peak`): a sampled sine's peak then errs
        by at most 3.5e-3 at 10 samples per period (1 - cos(pi/10) = 4.9e-2 unrefined),
        2.3e-4 at 20. False: the maxima of the samples.
    stride : int, optional
        The station envelopes (deflection, crawl, acceleration, twist) are sampled every
        ``stride``-th step; the recursion, its modal force and the observation and stress
        outputs stay at every step. Default 1 for the cubic force, 2 for the linear one: 10
        samples per period of the content limit either way, refined.
    disp_stride : int
        The deflection, crawl and twist envelopes are sampled every ``disp_stride``-th sample
        of the acceleration's (their content is lower; the refinement's error falls as the
        fourth power of the samples per period).
    force : {"cubic", "linear"}
        The modal force within a step: the cubic through the step's and its neighbours'
        samples, or the line through the step's two (the recursion is exact for either,
        :mod:`interaction.solver.moving_load_recursion`). The cubic at 10 steps per period
        errs less than the linear at 20 (``benchmarks/bench_moving_load.py``).
    mode_tol : float, optional
        Each station output (the deflection's dynamic increment with the twist, the
        acceleration) leaves out the modes whose summed bound ``max_t |x_n| max_j |Phi_jn|``
        is at most ``mode_tol`` of the output's own scale: the largest crawling deflection
        (and crawling twist) at the stations, the largest single mode's acceleration peak. An
        envelope then moves by at most that. Default 0: every mode kept, no bound formed. At
        round-off level (``10 eps`` of float32, 1.2e-6) the reference girder's passage leaves
        out 125 of 2,498 modes of the deflection and 59 of the acceleration, and the gathers
        of the kept columns and the bounds' sweeps cost more than the 4 % of GEMM saved
        (``benchmarks/bench_moving_load.py``); at 1e-4 the deflection leaves out 1,206.
    blas_threads : int or None
        BLAS threads for the GEMMs while the passage runs (threadpoolctl); None: as the
        process has them. 1 by default: on the 2-core machine shared with other jobs two
        threads spent 2.1 x the CPU time and 2.4 x the wall time of one on the reference
        passage (the threads spin waiting on each other), and a sweep runs one passage per
        core; on an idle machine None may be faster in wall time.

    Returns
    -------
    Envelopes

    Raises
    ------
    SimulationInputError
        Not a ModalBridge, a train with vehicles, a speed not > 0, a bad ``dt``, ``t_after``,
        ``gauge``, ``rail_spacing``, ``twist_base``, ``block``, ``stride``, ``force`` or
        ``mode_tol``.

    Examples
    --------
    A 20 m simply supported beam under one 100 kN force at 20 m/s (steps of 2 cm of travel):
    the crawling mid-span deflection is ``P L^3 / 48 EI`` (exact with the static correction),
    the dynamic one 12.9 % larger:

    >>> beam = ModalBridge.simply_supported(L=20.0, EI=1e10, mass_per_m=1e4, n_modes=4,
    ...                                     static_correction=True)
    >>> env = moving_load_passage(beam, Train.moving_forces([0.0], [1e5]), 20.0, dt=1e-3)
    >>> round(float(-env.stat_min[0, 100] / (1e5 * 20.0**3 / 48e10)), 6), float(env.x[0, 100])
    (1.0, 10.0)
    >>> round(float(env.phi_dyn()[0][0, 100]), 3)
    0.129
    """
    t_wall = time.perf_counter()
    args = (bridge, train, speed, dt, t_after, rail_weights, static_correction, cutoff_hz, gauge,
            rail_spacing, twist_base, dtype, block, refine, stride, disp_stride, force, mode_tol,
            t_wall)
    if blas_threads is None:
        return _passage(*args)
    with threadpool_limits(limits=int(blas_threads), user_api="blas"):
        return _passage(*args)


def _checked(bridge, train, speed, dt, t_after, cutoff_hz, gauge, rail_spacing, twist_base,
             stride, disp_stride, block, force, mode_tol, dtype):
    """The inputs of :func:`moving_load_passage` checked, with their defaults filled in:
    ``(speed, cutoff_hz, dt, t_after, rail_spacing, stride, disp_stride, block, mode_tol)``."""
    if not isinstance(bridge, ModalBridge):
        raise SimulationInputError(f"bridge: expected a ModalBridge, got {type(bridge).__name__}")
    if not isinstance(train, Train) or train.vehicles:
        raise SimulationInputError("train: expected a Train of moving constant forces (no vehicles: "
                                   "kind 'axles' or 'hslm_a'); use simulate for vehicles")
    if force not in FORCES:
        raise SimulationInputError(f"force: expected one of {', '.join(FORCES)}, got {force!r}")
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise SimulationInputError(f"speed: expected a number in m/s, got {speed!r}") from None
    if not (np.isfinite(speed) and speed > 0):
        raise SimulationInputError(f"speed: expected a finite speed > 0 m/s, got {speed!r}")
    fc = content_cutoff_hz(bridge.freq_hz) if cutoff_hz is None else float(cutoff_hz)
    if dt is None:
        dt = 1.0 / (STEPS_PER_PERIOD[force] * min(fc, float(bridge.freq_hz.max())))
    dt = float(dt)
    if not (np.isfinite(dt) and dt > 0):
        raise SimulationInputError(f"dt: expected a positive time step in s, got {dt!r}")
    f1 = float(bridge.freq_hz[0])
    t_after = 2.0 / f1 if t_after is None else float(t_after)
    if not (np.isfinite(t_after) and t_after >= 0):
        raise SimulationInputError(f"t_after: expected a duration >= 0 s, got {t_after!r}")
    for nm, v in (("gauge", gauge), ("twist_base", twist_base)):
        if not (np.isfinite(v) and v > 0):
            raise SimulationInputError(f"{nm}: expected a length > 0 m, got {v!r}")
    if rail_spacing is None:
        rail_spacing = bridge.meta.get("rail_spacing", gauge)
    rail_spacing = float(rail_spacing)
    if not (np.isfinite(rail_spacing) and rail_spacing > 0):
        raise SimulationInputError(f"rail_spacing: expected a length > 0 m, got {rail_spacing!r}")
    stride = STRIDE[force] if stride is None else int(stride)
    if stride < 1:
        raise SimulationInputError(f"stride: expected an integer >= 1, got {stride!r}")
    disp_stride = int(disp_stride)
    if disp_stride < 1:
        raise SimulationInputError(f"disp_stride: expected an integer >= 1, got {disp_stride!r}")
    block = int(block)
    if block < 1:
        raise SimulationInputError(f"block: expected an integer >= 1, got {block!r}")
    mode_tol = 0.0 if mode_tol is None else float(mode_tol)
    if not (np.isfinite(mode_tol) and 0 <= mode_tol < 1):
        raise SimulationInputError(f"mode_tol: expected a relative bound in [0, 1), got {mode_tol!r}")
    return speed, fc, dt, t_after, rail_spacing, stride, disp_stride, block, mode_tol


def _result(bridge, train, ctx, t, env, tenv, tmax, tmax_t, outs, outs_stat, outs_acc, t_wall):
    """The :class:`Envelopes` of a finished passage, from its station and output buffers."""
    nr, npt, nm = bridge.rail_phi.shape
    sh = (nr, npt)
    dt, n_obs, idx = ctx["dt"], ctx["n_obs"], ctx["twist_idx"]
    dmax, dmin, smax, smin, amax = env[0], -env[1], env[2], -env[3], env[4]
    dmax_t, dmin_t, _, _, amax_t = tenv
    so = slice(n_obs, None)
    st, sst = outs[:, so], outs_stat[:, so]
    smx, smx_t, smn, smn_t = _history_extremes(st, ctx["refine"])
    ssmx, _, ssmn, _ = _history_extremes(sst, ctx["refine"])
    meta = dict(ctx, n_steps=t.size - 1, n_modes=nm, n_stations=nr * npt, train=train.name,
                wall_s=time.perf_counter() - t_wall)
    meta.pop("n_obs")
    return Envelopes(
        speed=ctx["speed"], x=bridge.rail_x.copy(),
        disp_max=dmax.reshape(sh), disp_min=dmin.reshape(sh),
        disp_max_t=dmax_t.reshape(sh), disp_min_t=dmin_t.reshape(sh),
        stat_max=smax.reshape(sh), stat_min=smin.reshape(sh),
        acc_max=amax.reshape(sh), acc_max_t=amax_t.reshape(sh),
        twist_x=bridge.rail_x[0, idx].copy(), twist_max=tmax, twist_max_t=tmax_t,
        stress_names=list(bridge.stress_names),
        stress_max=smx, stress_min=smn, stress_max_t=smx_t * dt, stress_min_t=smn_t * dt,
        stress_stat_max=ssmx, stress_stat_min=ssmn,
        t=t, obs_disp=outs[:, :n_obs].copy(), obs_acc=outs_acc[:, :n_obs].copy(),
        obs_stat=outs_stat[:, :n_obs].copy(), stress=st.copy(), stress_stat=sst.copy(),
        cutoff_hz=ctx["cutoff_hz"], meta=meta)


def _first_pass(bridge, ax, P, xf, sp, coef, dtype, block, stride, sd, x_gone, outs, outs_stat,
                outs_acc, n_acc):
    """The recursion over the whole passage: the modes' accelerations ``qdd`` (first ``n_acc``
    modes) every ``stride``-th step, their increments ``dq`` and the crawl ``Ys`` every
    ``sd``-th, and the peaks of ``|dq|``, ``|qdd|`` of every mode (2, n_m)."""
    n_t, nm = xf.size, bridge.n_modes
    res, rx, npts, col0 = sp["res"], sp["rx"], sp["npts"], sp["col0"]
    n_st, nres, ncol = sp["KT"].shape[1], rx.size, int(npts.sum())
    dq = np.empty((-(-n_t // sd), nm), dtype=dtype)
    qdd = np.empty((-(-n_t // stride), nm), dtype=dtype)
    Ys = np.zeros((dq.shape[0], n_st), dtype=dtype)
    S, Sr = np.empty((block + 1, ncol)), np.empty((block + 1, nres))
    F = np.empty((block + 1, nm), dtype=dtype)
    Sall = np.empty((block // sd + 1, ncol + nres), dtype=dtype)
    w2, cdamp = bridge.omega**2, 2.0 * bridge.damping_ratio * bridge.omega
    state = np.zeros((7, nm))
    state[4, 0] = 1.0
    xpad = np.append(xf, xf[-1] + (xf[-1] - xf[-2] if n_t > 1 else 0.0))   # the cubic's last tap
    for m0 in range(0, n_t, block):
        nb = min(block, n_t - m0)
        ka, kd = slice(m0 // stride, m0 // stride + -(-nb // stride)), slice(m0 // sd, m0 // sd + -(-nb // sd))
        sl, Fb = slice(m0, m0 + nb), F[:nb + 1]
        # free vibration (t_after: 13 % of the default passage): no load, no modal force, no crawl
        loaded = xf[m0] <= x_gone
        if loaded:
            Sb, Srb = S[:nb + 1], Sr[:nb + 1]
            _spread_loads(xpad[m0:m0 + nb + 1], ax, P, sp["X"], sp["C"], npts, col0, rx, Sb, Srb,
                          sp["lo"], sp["hi"])
            Sd = Sb.astype(dtype, copy=False)
            _gemm_loaded(Sd, loaded_ranges(Sb, col0, npts), sp["cols_T"], Fb)
        else:
            Fb[:] = 0.0
        _recur(coef, w2, cdamp, Fb, state, sp["rows"], dq[kd], qdd[ka], outs[sl], outs_stat[sl],
               outs_acc[sl], stride, sd)
        if not loaded:
            continue
        if res is not None:
            r_out = Srb[:nb] @ sp["res_out"]
            outs[sl] -= r_out
            outs_stat[sl] -= r_out
        Sa = Sall[:kd.stop - kd.start]
        Sa[:, :ncol] = Sd[:nb:sd]
        Sa[:, ncol:] = Srb[:nb:sd]
        ranges = loaded_ranges(Sa, np.append(col0, ncol), np.append(npts, nres))
        _gemm_loaded(Sa, ranges, sp["KT"], Ys[kd])
    return dq, qdd[:, :n_acc], Ys, state[5:7]


def _second_pass(dq, qdd, Ys, keep_d, keep_a, PhiT, tws, nbs, dtype, refine):
    """The station envelopes from the first pass's samples, ``nbs`` samples per GEMM block:
    ``(env, tenv)`` (5, n_st; times in each quantity's samples) and the twist's ``(tmax,
    tmax_t)``."""
    twist, idx, tj0, tw, W10, scale = tws[:6]
    n_st = PhiT.shape[1]
    npt = n_st // 2 if twist else 0
    env, tenv, prev = np.full((5, n_st), -np.inf), np.zeros((5, n_st)), np.zeros((2, 3, n_st))
    tmax, tmax_t, tprev = np.full(idx.size, -1.0), np.zeros(idx.size), np.zeros((2, idx.size))
    uscale = scale if twist and W10 is None else 0.0
    U0 = np.zeros((nbs, npt), dtype=dtype)
    for rows, keep, quantity in ((dq, keep_d, "disp"), (qdd, keep_a, "acc")):
        every = keep.size == rows.shape[1]        # every mode kept: no copy of the columns
        Phk = PhiT[:rows.shape[1]] if every else np.ascontiguousarray(PhiT[keep])
        buf = np.empty((nbs, n_st), dtype=dtype)
        for k0 in range(0, rows.shape[0], nbs):
            rs = slice(k0, min(k0 + nbs, rows.shape[0]))
            Xb = buf[:rs.stop - k0]
            np.matmul(rows[rs] if every else rows[rs][:, keep], Phk, out=Xb)
            if quantity == "acc":
                _fold(Xb, k0, env[4:5], tenv[4:5], prev[:, 2], False, True, refine)
                continue
            Xb += Ys[rs]
            _fold(Xb, k0, env[0:2], tenv[0:2], prev[:, 0], True, False, refine)
            _fold(Ys[rs], k0, env[2:4], tenv[2:4], prev[:, 1], True, False, refine)
            if twist:
                U = (U0[:Xb.shape[0]] if W10 is None else
                     (Xb[:, :npt] - Xb[:, npt:2 * npt] @ W10.T.astype(dtype)) * dtype.type(scale))
                _twist_fold(Xb, U, k0, idx, tj0, tw, tmax, tmax_t, tprev, uscale, refine)
    return env, tenv, tmax, tmax_t


def _passage(bridge, train, speed, dt, t_after, rail_weights, static_correction, cutoff_hz, gauge,
             rail_spacing, twist_base, dtype, block, refine, stride, disp_stride, force, mode_tol,
             t_wall):
    """The body of :func:`moving_load_passage` (its BLAS threads already set)."""
    dtype = np.dtype(dtype)
    speed, fc, dt, t_after, rail_spacing, stride, disp_stride, block, mode_tol = _checked(
        bridge, train, speed, dt, t_after, cutoff_hz, gauge, rail_spacing, twist_base, stride,
        disp_stride, block, force, mode_tol, dtype)
    ax = np.ascontiguousarray(train.force_x, dtype=float)
    P = np.ascontiguousarray(train.forces, dtype=float)
    x0, x1 = bridge.x_start, bridge.x_end
    n_t = int(np.ceil(((x1 - x0 + train.length) / speed + t_after) / dt - 1e-9)) + 1
    t = np.arange(n_t) * dt
    sp = _station_space(bridge, rail_weights, static_correction, dtype)
    # the frequencies ascend (the modes-file contract): the modes that count are a prefix
    n_acc = int(np.searchsorted(bridge.freq_hz, fc * (1 + 1e-12), side="right"))
    coef = step_coefficients(bridge.omega, bridge.damping_ratio, dt, force)
    n_o = len(bridge.obs_names) + len(bridge.stress_names)
    outs, outs_stat, outs_acc = np.zeros((n_t, n_o)), np.zeros((n_t, n_o)), np.zeros((n_t, n_o))
    sd = stride * disp_stride
    block = -(-block // sd) * sd              # whole strides: every block samples at its row 0
    x_gone = x1 + 1e-9 * max(1.0, abs(x1)) - float(ax.min())   # the last axle has left
    dq, qdd, Ys, peaks = _first_pass(bridge, ax, P, x0 + speed * t, sp, coef, dtype, block,
                                     stride, sd, x_gone, outs, outs_stat, outs_acc, n_acc)
    tws = _twist_setup(bridge, twist_base, gauge, rail_spacing)
    keep_d, keep_a, bounds, scales = _mode_sets(peaks, n_acc, Ys, sp, tws, mode_tol)
    env, tenv, tmax, tmax_t = _second_pass(dq, qdd, Ys, keep_d, keep_a, sp["PhiT"], tws,
                                           block // stride, dtype, refine)
    tenv[:4] *= sd * dt
    tenv[4] *= stride * dt
    ctx = dict(speed=speed, dt=dt, t_after=t_after, n_modes_acc=n_acc,
               n_modes_disp_kept=int(keep_d.size), n_modes_acc_kept=int(keep_a.size),
               mode_tol=mode_tol, mode_bounds=bounds, mode_scales=scales, mode_peaks=peaks,
               force=force,
               static_correction=sp["res"] is not None, gauge=gauge, rail_spacing=rail_spacing,
               rail_weights=sp["w"].tolist(), twist_base=twist_base, twist_idx=tws[1].copy(),
               dtype=dtype.name, block=block, refine=bool(refine), stride=stride,
               disp_stride=disp_stride, cutoff_hz=fc, n_obs=len(bridge.obs_names))
    return _result(bridge, train, ctx, t, env, tenv, tmax, tmax_t * (sd * dt), outs, outs_stat,
                   outs_acc, t_wall)
