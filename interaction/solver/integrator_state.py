"""The work arrays of the time integrator (:func:`interaction.solver.integrator.run`).

What a passage keeps from one step to the next (each wheel's segments on the track lines and
on the residual line, the cross-compliance polynomials of each pair of wheels) and the scratch
of the contact iteration, in three named tuples made once per passage. The loop unpacks them
once: a field read inside the loop would cost a reference count each time.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = ["Slots", "ResidualWheels", "ContactScratch", "new_slots", "new_residual_wheels",
           "new_contact_scratch"]


class Slots(NamedTuple):
    """The wheels (``n_w``) on the track lines (``n_lines``) and the "slots" among them: the
    contact wheels on the bridge, in wheel order.

    Attributes
    ----------
    on : ndarray of bool, shape (n_w,)
        The wheel is on the track lines.
    slot : ndarray of int, shape (n_w,)
        A wheel's slot, -1 for none.
    kon : ndarray of int, shape (n_w,)
        A slot's wheel.
    wseg, wsx : ndarray, shape (n_w, n_lines)
        Each wheel's segment on each line (-1: none yet) and its local coordinate, m.
    sseg, ssx : ndarray, shape (n_w, n_lines)
        The same per slot.
    tseg, tsx : ndarray, shape (n_lines,)
        One slot's segments (scratch).
    phi : ndarray, shape (max(n_w, 1), n_m)
        The mode shapes under the slots.
    row : ndarray, shape (n_m,)
        One wheel's mode shapes (scratch).
    wm : ndarray, shape (n_w,)
        Modal rail displacement under a slot, m.
    pon : ndarray, shape (n_w,)
        Contact force of a slot, N.
    Wt : ndarray, shape (n_w, n_w)
        Modal cross-compliance between the slots, m/N.
    Gd : ndarray, shape (n_w,)
        Modal point compliance under each wheel, m/N.
    Gn : ndarray, shape (n_w,)
        Modal compliance between wheel ``k`` and wheel ``k - 1`` when both are contact wheels
        of one vehicle on the bridge (a bogie's two axles), 0 otherwise, m/N.
    pair_seg, pair_d0, pair_poly : ndarray
        The cross-compliance polynomials per pair of wheels
        (:func:`interaction.solver.integrator_steps.cross_compliance`; 0 pairs without the table).
    """

    on: np.ndarray
    slot: np.ndarray
    kon: np.ndarray
    wseg: np.ndarray
    wsx: np.ndarray
    sseg: np.ndarray
    ssx: np.ndarray
    tseg: np.ndarray
    tsx: np.ndarray
    phi: np.ndarray
    row: np.ndarray
    wm: np.ndarray
    pon: np.ndarray
    Wt: np.ndarray
    Gd: np.ndarray
    Gn: np.ndarray
    pair_seg: np.ndarray
    pair_d0: np.ndarray
    pair_poly: np.ndarray


class ResidualWheels(NamedTuple):
    """The wheels (``n_w``) on the residual line.

    Attributes
    ----------
    rseg : ndarray of int, shape (n_w,)
        Each wheel's segment on the residual line (-1: none).
    rj0 : ndarray of int, shape (n_w,)
        First station of its 4-station stencil, -1 off the line.
    rw : ndarray, shape (max(n_w, 1), 4)
        The stencil's weights.
    cst : ndarray, shape (3,)
        Scratch of :func:`interaction.solver.residual.stencil_in`.
    rl : ndarray of int, shape (n_w,)
        The wheels on the residual line.
    rpos : ndarray of int, shape (n_w,)
        A wheel's position in ``rl``, -1 for none.
    Gw : ndarray, shape (n_w, n_w)
        Residual flexibility between the wheels of ``rl``, m/N.
    wres : ndarray, shape (n_w,)
        Residual deflection under a contact wheel from the moving constant forces, m.
    """

    rseg: np.ndarray
    rj0: np.ndarray
    rw: np.ndarray
    cst: np.ndarray
    rl: np.ndarray
    rpos: np.ndarray
    Gw: np.ndarray
    wres: np.ndarray


class ContactScratch(NamedTuple):
    """Work arrays of the contact iteration, for ``n_w`` wheels (``n_c`` of them contact
    wheels), ``nw_max`` wheels per vehicle and ``n_m`` modes.

    Attributes
    ----------
    q_it : ndarray, shape (n_m,)
        Modal coordinates of the iterate (without the table).
    w, dl, R, Hd, dP : ndarray, shape (n_w,)
        Rail displacement (m), compression (m), force residual (N), Hertz tangent (N/m) and
        force update (N) of each wheel.
    J, rj : ndarray, shape (nw_max, nw_max), (nw_max,)
        One vehicle's Newton system.
    cw : ndarray of int, shape (n_c,)
        The contact wheels.
    Jg, rg, zw, dz : ndarray, shape (n_c, n_c), (n_c,), (n_c,), (n_c,)
        The coupled Newton system on the compressions ``z`` (m) and ``dP/dz``.
    """

    q_it: np.ndarray
    w: np.ndarray
    dl: np.ndarray
    R: np.ndarray
    Hd: np.ndarray
    dP: np.ndarray
    J: np.ndarray
    rj: np.ndarray
    cw: np.ndarray
    Jg: np.ndarray
    rg: np.ndarray
    zw: np.ndarray
    dz: np.ndarray


@njit(cache=True)
def new_slots(n_w, n_m, n_lines, table):
    """Zeroed :class:`Slots` for ``n_w`` wheels, ``n_m`` modes, ``n_lines`` track lines (the
    pair polynomials only when ``table``).

    Examples
    --------
    >>> s = new_slots(3, 5, 2, False)
    >>> s.phi.shape, int(s.wseg.min()), s.pair_poly.shape
    ((3, 5), -1, (0, 0, 7))
    """
    n_pair = n_w if table else 0
    return Slots(np.zeros(n_w, dtype=np.bool_), np.zeros(n_w, dtype=np.int64),
                 np.zeros(n_w, dtype=np.int64), np.full((n_w, n_lines), -1, dtype=np.int64),
                 np.zeros((n_w, n_lines)), np.zeros((n_w, n_lines), dtype=np.int64),
                 np.zeros((n_w, n_lines)), np.zeros(n_lines, dtype=np.int64), np.zeros(n_lines),
                 np.zeros((max(n_w, 1), n_m)), np.zeros(n_m), np.zeros(n_w), np.zeros(n_w),
                 np.zeros((n_w, n_w)), np.zeros(n_w), np.zeros(n_w),
                 np.full((n_pair, n_pair, 2), -1, dtype=np.int64), np.zeros((n_pair, n_pair)),
                 np.zeros((n_pair, n_pair, 7)))


@njit(cache=True)
def new_residual_wheels(n_w):
    """:class:`ResidualWheels` for ``n_w`` wheels, none on the line yet.

    Examples
    --------
    >>> r = new_residual_wheels(2)
    >>> r.rseg.tolist(), r.rw.shape
    ([-1, -1], (2, 4))
    """
    return ResidualWheels(np.full(n_w, -1, dtype=np.int64), np.full(n_w, -1, dtype=np.int64),
                          np.zeros((max(n_w, 1), 4)), np.empty(3), np.zeros(n_w, dtype=np.int64),
                          np.full(n_w, -1, dtype=np.int64), np.zeros((n_w, n_w)), np.zeros(n_w))


@njit(cache=True)
def new_contact_scratch(wheel_veh, nw_max, n_m):
    """:class:`ContactScratch` for the wheels of vehicles ``wheel_veh`` (-1: a moving force).

    Examples
    --------
    >>> c = new_contact_scratch(np.array([0, 0, -1]), 2, 4)
    >>> c.cw.tolist(), c.J.shape, c.q_it.shape
    ([0, 1], (2, 2), (4,))
    """
    n_w = wheel_veh.shape[0]
    n_c = 0
    for k in range(n_w):
        if wheel_veh[k] >= 0:
            n_c += 1
    cw = np.zeros(n_c, dtype=np.int64)
    n_c = 0
    for k in range(n_w):
        if wheel_veh[k] >= 0:
            cw[n_c] = k
            n_c += 1
    return ContactScratch(np.zeros(n_m), np.zeros(n_w), np.zeros(n_w), np.zeros(n_w),
                          np.zeros(n_w), np.zeros(n_w), np.zeros((nw_max, nw_max)),
                          np.zeros(nw_max), cw, np.zeros((n_c, n_c)), np.zeros(n_c),
                          np.zeros(n_c), np.zeros(n_c))
