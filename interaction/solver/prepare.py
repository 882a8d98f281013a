"""The integrator's arguments for one passage, built and checked (:func:`prepare_run`).

:func:`prepare_run` validates the inputs of :func:`interaction.solver.simulate.simulate` and
builds the groups of :func:`interaction.solver.integrator.run`: the time grid
(:mod:`interaction.solver.time_grid`), the irregularity under every wheel (faded in with a
cosine ramp from the leading wheel's start to the bridge entrance), the vehicles' padded
matrices, the residual flexibility in effect, the track lines with, where it pays, the table
of the modal cross-compliance (:func:`use_cross_table`), and the output buffers.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .errors import SimulationInputError
from .integrator_groups import Control, Modal, Outputs, Residual, TimeGrid, Track, Vehicles, Wheels
from .integrator_steps import cross_band, cross_compliance_table, modal_flexibility
from .modal_bridge import ModalBridge
from .time_grid import time_grid
from .trains import Train
from .vehicles import Vehicle

__all__ = ["STATIC_CORRECTION", "TABLE_COST", "TABLE_MAX_BYTES", "KERNEL_GROUPS", "PreparedRun",
           "prepare_run", "use_cross_table"]


STATIC_CORRECTION = ("outputs", "coupled", "off")

# The cross-compliance table pays when it costs less than the sweeps over the modes it saves.
# Measured on the reference girder (1,593 modes, one thread, the paper's train): the table
# costs 0.5 ns per (segment pair of its band, plus 64 of a block) x mode; it saves 0.6 ns per
# (step x contact wheel on the bridge x mode) at 2.4 iterations per step (64 against 104 us
# per step with the whole train on the bridge), and about half of the train is on the bridge
# over a passage: break-even at ~2 segment pairs per (step x contact wheel); TABLE_COST = 3
# keeps the sweeps where fewer iterations per step would leave the table's gain in doubt. At
# 2.0 iterations per step (the Newton step holding a bogie's axle pairs) the same passage takes
# 45 us a step with the table and 58 us without (1,618 modes, another machine): still the table.
TABLE_COST = 3.0
TABLE_MAX_BYTES = 2**29


def use_cross_table(n_seg, n_band, n_steps, n_contact, n_lines):
    """Whether :func:`interaction.solver.integrator.run` gets the cross-compliance table.

    One track line only (the table pairs the segments of one line), and only when the table
    (``n_seg x n_band`` blocks of 16 sums over the modes, built in blocks of 64 segments)
    costs less than the sweeps over the modes it saves (one per iteration and contact wheel),
    with the measured ratio ``TABLE_COST``, and holds at most ``TABLE_MAX_BYTES``.

    Examples
    --------
    >>> use_cross_table(426, 152, 54584, 40, 1)       # the reference girder, the paper's train
    True
    >>> use_cross_table(2799, 1961, 54584, 40, 1)     # 0.25 m stations: sweep the modes
    False
    """
    if n_lines != 1 or n_contact == 0:
        return False
    if n_seg * n_band * 128 > TABLE_MAX_BYTES:
        return False
    return TABLE_COST * n_seg * (n_band + 64) <= n_steps * n_contact


@dataclass
class PreparedRun:
    """The integrator's arguments for one passage and what the Result needs besides.

    Attributes
    ----------
    bridge : ModalBridge
    train : Train
    irregularity : Irregularity or None
    static_correction : {"outputs", "coupled", "off"}
        The correction in effect ("off" for a bridge without one).
    run_in : float
        Approach track in front of the bridge at t = 0, m.
    t_after : float
        Free vibration after the last wheel leaves the bridge, s.
    tol : float
        Relative tolerance of the contact forces.
    max_iter : int
    store_modal : bool
    x0 : float
        Bridge entrance (global X), m.
    t, x_front : ndarray, shape (n_steps + 1,)
        Time (s) and the leading wheel's global X (m) at every output row.
    grid, modal, track, residual, vehicles, wheels, control, outputs
        The groups of :func:`interaction.solver.integrator.run`, in that order (see their
        classes in :mod:`interaction.solver.integrator`); ``outputs`` is written by the run.
    t_wall : float
        ``time.perf_counter()`` at the start of the set-up, s.
    """

    bridge: ModalBridge
    train: Train
    irregularity: object
    static_correction: str
    run_in: float
    t_after: float
    tol: float
    max_iter: int
    store_modal: bool
    x0: float
    t: np.ndarray
    x_front: np.ndarray
    grid: TimeGrid
    modal: Modal
    track: Track
    residual: Residual
    vehicles: Vehicles
    wheels: Wheels
    control: Control
    outputs: Outputs
    t_wall: float

    @property
    def args(self) -> tuple:
        """The arguments of :func:`interaction.solver.integrator.run` (and of the numpy twin)."""
        return self.kernel_args()

    def kernel_args(self, **groups) -> tuple:
        """The integrator's arguments with some groups replaced, e.g.
        ``kernel_args(grid=run.grid._replace(n_steps=100), outputs=run.outputs.filled())``."""
        unknown = set(groups) - set(KERNEL_GROUPS)
        if unknown:
            raise TypeError(f"kernel_args: no group {sorted(unknown)}; the groups are "
                            f"{list(KERNEL_GROUPS)}")
        return tuple(groups[g] if g in groups else getattr(self, g) for g in KERNEL_GROUPS)

    @property
    def dt(self) -> float:
        """Time step, s."""
        return self.grid.dt

    @property
    def n_steps(self) -> int:
        return self.grid.n_steps

    @property
    def speed(self) -> float:
        """m/s."""
        return self.grid.speed

    @property
    def x_head0(self) -> float:
        """Global X of the leading wheel at t = 0, m."""
        return self.grid.x_front0


KERNEL_GROUPS = ("grid", "modal", "track", "residual", "vehicles", "wheels", "control", "outputs")


def prepare_run(bridge, train, speed, irregularity=None, *, dt=None, t_after=None, t_end=None,
                run_in=None, rail_weights=None, tol=1e-7, max_iter=30, store_modal=False,
                static_correction="outputs", cross_table=None) -> PreparedRun:
    """Validate the inputs of :func:`interaction.solver.simulate.simulate` and build the integrator's arrays.

    ``cross_table``: give the integrator the table of the modal cross-compliance between the
    wheels (True), sweep the modes in every iteration instead (False), or choose by
    :func:`use_cross_table` (None); the iterates are the same to rounding."""
    t_wall = time.perf_counter()
    train, speed = _check_inputs(bridge, train, speed, tol, max_iter, static_correction,
                                 cross_table)
    grid, run_in, t_after = time_grid(bridge, train, speed, irregularity, dt, t_after, t_end,
                                      run_in)
    t = np.arange(grid.n_steps + 1) * grid.dt
    x_front = grid.x_front0 + speed * t
    r = _irregularity_under_wheels(irregularity, train, x_front, grid.x_front0, bridge.x_start)
    vehicles, wheels = _vehicles_and_wheels(train, grid.dt, r)
    n_contact = int(np.count_nonzero(wheels.veh >= 0))
    p_ref = float(np.abs(wheels.P0).max()) if wheels.P0.size else 1.0
    residual, in_effect = _residual(bridge, rail_weights, static_correction)
    return PreparedRun(
        bridge=bridge, train=train, irregularity=irregularity, static_correction=in_effect,
        run_in=run_in, t_after=t_after, tol=tol, max_iter=max_iter, store_modal=store_modal,
        x0=bridge.x_start, t=t, x_front=x_front, grid=grid,
        modal=Modal(bridge.omega, bridge.damping_ratio,
                    # rows with the modes contiguous: each output's sum is a unit-stride sweep
                    np.ascontiguousarray(bridge.obs_phi, dtype=float),
                    np.ascontiguousarray(bridge.stress_phi, dtype=float)),
        track=_track(bridge, rail_weights, grid, wheels.off[:n_contact], cross_table),
        residual=residual, vehicles=vehicles, wheels=wheels,
        control=Control(float(tol), p_ref, int(max_iter), bool(store_modal)),
        outputs=_allocate_outputs(bridge, grid.n_steps, vehicles.ndof.size, wheels.veh.size,
                                  store_modal),
        t_wall=t_wall)


def _check_inputs(bridge, train, speed, tol, max_iter, static_correction, cross_table):
    """The checks of :func:`prepare_run` that need no time grid; returns (Train, speed)."""
    if static_correction not in STATIC_CORRECTION:
        raise SimulationInputError(f"static_correction: expected one of {list(STATIC_CORRECTION)}, "
                                   f"got {static_correction!r}")
    if not isinstance(bridge, ModalBridge):
        raise SimulationInputError(f"bridge: expected a ModalBridge, got {type(bridge).__name__}")
    if isinstance(train, Vehicle):
        train = Train(vehicles=[train], offsets=[0.0], name=train.name)
    if not isinstance(train, Train):
        raise SimulationInputError(f"train: expected a Train or a Vehicle, got {type(train).__name__}")
    try:
        speed = float(speed)
    except (TypeError, ValueError):
        raise SimulationInputError(f"speed: expected a number in m/s, got {speed!r}") from None
    if not np.isfinite(speed) or speed < 0:
        raise SimulationInputError(f"speed: expected a finite speed >= 0 m/s, got {speed!r}")
    if not (np.isfinite(tol) and tol > 0):
        raise SimulationInputError(f"tol: expected a positive tolerance, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise SimulationInputError(f"max_iter: expected an integer >= 1, got {max_iter!r}")
    if cross_table not in (None, True, False):
        raise SimulationInputError(f"cross_table: expected None, True or False, "
                                   f"got {cross_table!r}")
    return train, speed


def _irregularity_under_wheels(irregularity, train, x_front, x_head0, x0):
    """The profile under every contact wheel at every step, faded in up to the bridge entrance
    ``x0``: (n_steps + 1, n_wheels), m (0 for the moving forces)."""
    wheel_off = train.wheel_positions()
    k = sum(v.n_wheels for v in train.vehicles)           # the contact wheels come first
    r = np.zeros((x_front.size, train.n_wheels))
    if irregularity is None or k == 0:
        return r
    off = wheel_off[:k]
    lead = x0 - x_head0
    # the first and the last position the profile is read at (the ramp's zeros are not read)
    cut = x_head0 if lead > 0 else x0
    first = np.searchsorted(x_front, cut - off, side="right" if lead > 0 else "left")
    used = first < x_front.size
    if not used.any():
        return r
    lo = float(np.min(x_front[first[used]] + off[used]))
    hi = float(x_front[-1] + off.max())
    irregularity.elevation(np.array([lo, hi]))          # the range check of a measured profile
    z = irregularity.under_wheels(x_front, off)
    # the ramp only where it is below 1: the rows before the last wheel reaches the bridge
    n_ramp = int(np.searchsorted(x_front, x0 - off.min(), side="left"))
    xw = x_front[:n_ramp, None] + off[None, :]
    if lead > 0:
        ramp = 0.5 * (1.0 - np.cos(np.pi * np.clip((xw - x_head0) / lead, 0.0, 1.0)))
    else:
        ramp = (xw >= x0).astype(float)
    z[:n_ramp] *= ramp
    r[:, :k] = z
    return r


def _vehicles_and_wheels(train, dt, r):
    """The vehicles' matrices padded to the largest, and every wheel's data: (Vehicles, Wheels)."""
    vehs = train.vehicles
    n_v = len(vehs)
    nd_max = max([v.n_dof for v in vehs], default=1)
    nw_max = max([v.n_wheels for v in vehs], default=1)
    a0, a1 = 4.0 / dt**2, 2.0 / dt
    veh = Vehicles(ndof=np.array([v.n_dof for v in vehs], dtype=np.int64),
                   M=np.zeros((n_v, nd_max, nd_max)), C=np.zeros((n_v, nd_max, nd_max)),
                   Kinv=np.zeros((n_v, nd_max, nd_max)), fg=np.zeros((n_v, nd_max)),
                   body=np.array([v.body_dof for v in vehs], dtype=np.int64),
                   u0=np.zeros((n_v, nd_max)),
                   nw=np.array([v.n_wheels for v in vehs], dtype=np.int64),
                   wheels=np.zeros((n_v, nw_max), dtype=np.int64))
    n_w = train.n_wheels
    wh = Wheels(veh=-np.ones(n_w, dtype=np.int64), dof=np.zeros(n_w, dtype=np.int64),
                off=train.wheel_positions(), G=np.ones(n_w), nc=np.ones(n_w), F=np.zeros(n_w),
                P0=np.zeros(n_w), r=r)
    k = 0
    for iv, v in enumerate(vehs):
        nd = v.n_dof
        keff = v.K + a1 * v.C + a0 * v.M
        try:
            veh.Kinv[iv, :nd, :nd] = np.linalg.inv(keff)
        except np.linalg.LinAlgError:
            raise SimulationInputError(f"train: vehicle {iv} ({v.name!r}) has a singular effective "
                                       "stiffness K + 2C/dt + 4M/dt^2") from None
        veh.M[iv, :nd, :nd], veh.C[iv, :nd, :nd] = v.M, v.C
        veh.fg[iv, :nd] = v.gravity_force()
        u0, p0 = v.static_state()
        veh.u0[iv, :nd] = u0
        for i, d in enumerate(v.wheel_dofs):
            veh.wheels[iv, i] = k
            wh.veh[k], wh.dof[k] = iv, d
            wh.G[k], wh.nc[k] = v.hertz_G, v.contacts_per_wheel
            wh.P0[k] = p0[i]
            k += 1
    wh.F[k:] = train.forces
    wh.P0[k:] = train.forces
    return veh, wh


def _residual(bridge, rail_weights, static_correction):
    """The residual flexibility the run uses, and the correction in effect: (Residual, str)."""
    res = bridge.residual_line(rail_weights) if static_correction != "off" else None
    if res is None:
        n_obs, n_s = len(bridge.obs_names), len(bridge.stress_names)
        return Residual(np.zeros(0), np.zeros((0, 0)), np.zeros((n_obs, 0)),
                        np.zeros((n_s, 0))), "off"
    G = res.G if static_correction == "coupled" else np.zeros((0, 0))
    return Residual(res.x, G, res.obs, res.stress), static_correction


def _track(bridge, rail_weights, grid, contact_off, cross_table):
    """The track lines and, where it pays (or is asked for), the cross-compliance table.

    ``contact_off``: the contact wheels' positions along the train, m."""
    # float32 coefficients: see the integrator's docstring
    line_x, line_c, line_npts = bridge.track_lines(rail_weights, dtype=np.float32)
    k = contact_off.size
    spread = float(np.ptp(contact_off)) if k else 0.0
    reach = spread + 1e-6 * (1.0 + spread)           # rounding of the wheel positions
    n_band = cross_band(line_x, line_npts, reach)
    if cross_table is None:
        cross_table = use_cross_table(int(line_npts[0]) - 1, n_band, grid.n_steps, k,
                                      line_x.shape[0])
    if cross_table and line_x.shape[0] != 1:
        raise SimulationInputError(f"cross_table: the table needs one track line, the rails give "
                                   f"{line_x.shape[0]} (different stations)")
    if cross_table and k:
        bj = modal_flexibility.py_func(bridge.omega, bridge.damping_ratio, grid.dt)
        cross = cross_compliance_table(line_x, line_c, line_npts, bj, reach)
    else:
        cross = np.zeros((0, 1, 4, 4))
    return Track(line_x, line_c, line_npts, cross)


def _allocate_outputs(bridge, n_steps, n_v, n_w, store_modal):
    """Zeroed output buffers of :func:`interaction.solver.integrator.run`."""
    n_t = n_steps + 1
    n_obs, n_s, n_m = len(bridge.obs_names), len(bridge.stress_names), bridge.n_modes
    nq = n_t if store_modal else 0
    return Outputs(obs_d=np.zeros((n_t, n_obs)), obs_a=np.zeros((n_t, n_obs)),
                   stress=np.zeros((n_t, n_s)), car_acc=np.zeros((n_t, n_v)),
                   P=np.zeros((n_t, n_w)), iterations=np.zeros(n_t, dtype=np.int64),
                   q=np.zeros((nq, n_m)), qd=np.zeros((nq, n_m)))
