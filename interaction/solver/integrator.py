"""The time integrator: Newmark (average acceleration) with iterated Hertz contact.

Bridge (paper eq. 7, modal, decoupled) and vehicles (eq. 1, block-diagonal) are advanced
by Newmark's average-acceleration rule (beta = 1/4, gamma = 1/2).  For given contact
forces P both are linear:

    q = q_hat - b * (Phi_w^T P)            (b_j = 1 / (omega_j^2 + 4 xi_j omega_j/dt + 4/dt^2))
    u = u_hat + Keff^-1[:, wheels] P

and the displacement and stress outputs are

    y = y_phi . q - sum_l G_y(x_l) P_l

with ``G_y`` the residual flexibility of the truncated modes (the static correction,
:mod:`interaction.solver.modal_bridge`; zero without it), summed over every wheel on the bridge,
moving constant forces included; it is quasi-static and adds nothing to the accelerations.
The rail displacement under wheel k is ``w_k = phi_k . q``, or, with the correction coupled
into the contact, ``w_k = phi_k . q - sum_l G(x_k, x_l) P_l``.  The contact forces solve
``P_k = H(w_k + r_k - u_k)`` (Hertz, no tension), iterated by Newton's method until the
remaining error, ``max |dP|`` or, once the iteration contracts linearly at rate rho,
``rho/(1 - rho) max |dP|``, is <= ``tol * P_ref``.  The first guess is the linear
extrapolation of the last two steps' forces.  A step that needs more than ``max_iter``
iterations stops the run and is reported (never a silent result).

The iteration needs the rail displacements of an iterate only at the wheels:

    w = Phi_w q_hat - W P,      W = Phi_w diag(b) Phi_w^T      (wheels x wheels)

``W`` is the modal cross-compliance between the wheels over one step.  On a bridge with one
track line it comes from a table built once per passage
(:func:`interaction.solver.integrator_steps.cross_compliance_table`): the mode shapes are cubic on
each segment, so ``W`` between two wheels is a bicubic in their positions whose 16
coefficients, one sum over the modes each, are tabulated for every pair of segments within
a train length.  The wheels move together, so while two wheels stay on their segments
their ``W`` is a polynomial of degree 6 in the distance travelled, held per pair and rebuilt
from the table when one of them enters another segment
(:func:`interaction.solver.integrator_steps.cross_compliance`): a step costs 6 products per pair
of wheels and the iterations none over the modes.  Without the table (track lines with
different stations, or stations so dense that the table would cost more than the sweeps it
saves, see :func:`interaction.solver.simulate.use_cross_table`) each iteration sweeps (wheels on the
bridge) x (modes) twice, for ``w = Phi_w q`` of the iterate and for the update of the modal
force ``Phi_w^T dP`` (fusing the two sweeps over tiles of modes measured no faster: ``Phi_w``
of the paper's 40 wheels stays in the second-level cache).  Both give the same iterates to
rounding.

The residual enters the contact only when it is coupled (``static_correction="coupled"`` of
:func:`interaction.solver.simulate`; by default it corrects the outputs alone, ``res_G`` empty).
Without it the Newton Jacobian ``I + diag(H') (A + W_v)`` (A: the vehicles' exact wheel
compliance blocks; W_v: the modal point compliance under each wheel and the modal compliance
between consecutive wheels of a vehicle, a bogie's two axles) is block-diagonal and solved
vehicle by vehicle; the rest of the modal cross-compliance between wheels, divided by
~4/dt^2, is left to the iteration.  With the paper's train on the coarse girder its
contraction rate is ~3e-3, and 6e-3 with the point compliances alone: the axles of a bogie,
2.5 m apart, are the most strongly coupled wheels (a correlation of their mode shapes of
~0.75); their compliance takes the iteration from 2.74 to 2.01 iterations a step, for one
sum over the modes per pair of axles.  Coupled, the wheels couple through ``G``, which is not local
(on the coarse girder a row of it is still 25 % of its diagonal 40 m away) and as stiff as the
contact (``H' G_kk ~ 1``): a vehicle-by-vehicle iteration would not converge (measured
spectral radius 0.75-1.01).  Each iteration is then one dense Newton step over all contact
wheels on the compression form ``F(z) = delta(P(z)) - G_H z`` with ``P = n_c z^1.5``
(Jacobian ``G_H I + (A + diag(W_kk) + G) diag(dP/dz)``): in the force form the tangent
``H'`` vanishes at lift-off and the iterates can cycle between contact and lift-off (seen on
a beam whose residual is 3 times the contact flexibility), in the compression form they do
not.  The Jacobian is refactored while the forces still move by more than 1 % of P_ref and
reused (chord) after that, when it no longer changes.

Cost per step, with the table: two sweeps over (wheels on the bridge) x (modes), the spline
evaluation of the mode shapes fused with ``Phi_w q_hat``, and the modal force ``Phi_w^T P``
of the converged forces, plus 6 products per pair of wheels; without it the spline sweep
(fused with the point compliance and the predictor's modal force) and two sweeps per
iteration.  On the reference girder (1,618 modes, the paper's 40 wheels on the bridge,
2.0 iterations per step) a step takes ~45 us with the table and ~58 us without (the spline
sweep about half of it), the table ~0.1 s per passage.  The residual on the outputs adds a 4-station stencil per wheel
(:func:`interaction.solver.residual.stencil`) and 4 products per wheel and output; coupled, a
(wheels x wheels) table per step (16 products per pair), its factorisation and a
(wheels x wheels) product per iteration.  The spline coefficients are passed as float32
(rounding 6e-8 of a shape's amplitude, far below any modelling error) to halve the memory
traffic of the spline sweep; arithmetic is float64 (float32 mode shapes under the wheels
measure no faster and move the accelerations by 3e-5).
:func:`interaction.solver.integrator_numpy.run_numpy` is the same step in plain numpy (with ``W``
formed from the mode shapes), the reference of the tests and the benchmark.

The arrays are passed to :func:`run` in a few groups (:class:`TimeGrid`, :class:`Modal`,
:class:`Track`, :class:`Residual`, :class:`Vehicles`, :class:`Wheels`, :class:`Control`,
:class:`Outputs`, in :mod:`interaction.solver.integrator_groups`: numba takes named tuples, not
dataclasses), built by :func:`interaction.solver.simulate.prepare_run`. Its work arrays are made in
:mod:`interaction.solver.integrator_state`, the vehicles' predictor and update are in
:mod:`interaction.solver.integrator_vehicles`, the coupled correction's Newton step in
:mod:`interaction.solver.integrator_coupled`; the step's hot loops over wheels and modes stay in
:func:`run`, where their arrays are bound once per passage (a jitted call costs a reference
count per array it is passed: the loop split into calls per step and per iteration measured
8-20 % slower).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fem.jit import invalidate_stale_cache

from .contact import hertz_force, hertz_tangent
from .integrator_coupled import coupled_step, residual_between_wheels
from .integrator_groups import Control, Modal, Outputs, Residual, TimeGrid, Track, Vehicles, Wheels
from .integrator_state import new_contact_scratch, new_residual_wheels, new_slots
from .integrator_steps import cross_compliance, locate, modal_flexibility, residual_output, segment, \
    shape_row, solve_small, wheel_ahead_slot
from .integrator_vehicles import predict_vehicles, update_vehicles
from .residual import stencil_in

# every module whose jitted functions are compiled into run, directly or through a callee
invalidate_stale_cache(__name__, [".contact", ".integrator_coupled", ".integrator_state",
                                  ".integrator_steps", ".integrator_vehicles", ".residual"])

__all__ = ["run", "TimeGrid", "Modal", "Track", "Residual", "Vehicles", "Wheels", "Control",
           "Outputs"]


@njit(cache=True, fastmath=True)
def run(grid, modal, track, residual, vehicles, wheels, control, out):
    """Time loop.  Returns (status, step): status 0 = done, 1 = contact iteration failed at
    step, 2 = two wheels further apart than the cross-compliance table reaches.

    The arguments are the groups :class:`TimeGrid`, :class:`Modal`, :class:`Track`,
    :class:`Residual`, :class:`Vehicles`, :class:`Wheels`, :class:`Control` and
    :class:`Outputs` (written), as :func:`interaction.solver.simulate.prepare_run` builds them.
    """
    dt, n_steps, x_front0, speed = grid.dt, grid.n_steps, grid.x_front0, grid.speed
    omega, xi, obs_phi, stress_phi = modal.omega, modal.xi, modal.obs_phi, modal.stress_phi
    line_x, line_c, line_npts, cross = track.line_x, track.line_c, track.line_npts, track.cross
    res_x, res_G, res_obs, res_stress = residual.x, residual.G, residual.obs, residual.stress
    veh_ndof, veh_M, veh_C, veh_Kinv = vehicles.ndof, vehicles.M, vehicles.C, vehicles.Kinv
    veh_fg, veh_body, veh_u0 = vehicles.fg, vehicles.body, vehicles.u0
    veh_nw, veh_wheels = vehicles.nw, vehicles.wheels
    wheel_veh, wheel_dof, wheel_off = wheels.veh, wheels.dof, wheels.off
    wheel_G, wheel_nc, wheel_F, P0, r = wheels.G, wheels.nc, wheels.F, wheels.P0, wheels.r
    tol, p_ref, max_iter, store_q = control.tol, control.p_ref, control.max_iter, control.store_q
    out_obs_d, out_obs_a, out_stress, out_car_acc = out.obs_d, out.obs_a, out.stress, out.car_acc
    out_P, out_iter, out_q, out_qd = out.P, out.iterations, out.q, out.qd
    n_m = omega.shape[0]
    n_w = wheel_veh.shape[0]
    n_v = veh_ndof.shape[0]
    nd_max = veh_M.shape[1]
    a0 = 4.0 / (dt * dt)
    a1 = 2.0 / dt
    a2 = 4.0 / dt
    # bridge state
    q = np.zeros(n_m)
    qd = np.zeros(n_m)
    qdd = np.zeros(n_m)
    q_hat = np.zeros(n_m)
    b = modal_flexibility(omega, xi, dt)
    cdamp = np.empty(n_m)
    for j in range(n_m):
        cdamp[j] = 2.0 * xi[j] * omega[j]
    fmod = np.zeros(n_m)
    # vehicle state
    u = veh_u0.copy()
    v = np.zeros((n_v, nd_max))
    a = np.zeros((n_v, nd_max))
    u_hat = np.zeros((n_v, nd_max))
    rhs = np.zeros(nd_max)
    # the work arrays, bound once (see integrator_state)
    n_lines = line_x.shape[0]
    table = cross.shape[0] > 0
    on, slot, kon, wseg, wsx, sseg, ssx, tseg, tsx, phi, row, wm, pon, Wt, Gd, Gn, pair_seg, \
        pair_d0, pair_poly = new_slots(n_w, n_m, n_lines, table)
    rseg, rj0, rw, cst, rl, rpos, Gw, wres = new_residual_wheels(n_w)
    q_it, w, dl, R, Hd, dP, J, rj, cw, Jg, rg, zw, dz = new_contact_scratch(
        wheel_veh, veh_wheels.shape[1], n_m)
    P = P0.copy()
    P_prev = P0.copy()
    n_obs = obs_phi.shape[0]
    n_s = stress_phi.shape[0]
    n_res = res_x.shape[0]
    couple = res_G.shape[0] > 0
    n_rl = 0
    coupled = False
    refactor = True

    # step 0 outputs (initial state: q = 0 is the self-weight state), every row written so
    # that no output relies on a zeroed buffer
    for k in range(n_w):
        out_P[0, k] = P[k] if wheel_veh[k] >= 0 else wheel_F[k]
    for iv in range(n_v):
        out_car_acc[0, iv] = 0.0
    out_obs_d[0, :] = 0.0
    out_obs_a[0, :] = 0.0
    out_stress[0, :] = 0.0
    out_iter[0] = 0
    if store_q:
        out_q[0, :] = 0.0
        out_qd[0, :] = 0.0

    for n in range(n_steps):
        t1 = (n + 1) * dt
        xf = x_front0 + speed * t1
        # ---- bridge predictor: q_hat of this step was formed with the last update
        # ---- contact-force predictor: linear extrapolation while in contact
        for k in range(n_w):
            if wheel_veh[k] >= 0:
                pg = 2.0 * P[k] - P_prev[k]
                P_prev[k] = P[k]
                if P[k] > 0.0 and pg > 0.0:
                    P[k] = pg
        # ---- the wheels on the track lines: moving constant forces go straight into q_hat,
        # contact wheels on the bridge get a slot
        n_on = 0
        n_rl = 0
        for k in range(n_w):
            xk = xf + wheel_off[k]
            seg_i = wseg[k]
            seg_s = wsx[k]
            on[k] = locate(xk, line_x, line_npts, seg_i, seg_s)
            Gd[k] = 0.0
            Gn[k] = 0.0
            slot[k] = -1
            rpos[k] = -1
            wres[k] = 0.0
            if n_res > 0:
                ir = segment(res_x, n_res, xk, rseg[k])
                rseg[k] = ir
                rj0[k] = stencil_in(res_x, n_res, xk, ir, rw[k], cst) if ir >= 0 else -1
                if rj0[k] >= 0:
                    rl[n_rl] = k
                    rpos[k] = n_rl
                    n_rl += 1
            if not on[k]:
                continue
            if wheel_veh[k] < 0:
                shape_row(line_c, seg_i, seg_s, row)
                fk = wheel_F[k]
                for j in range(n_m):
                    q_hat[j] -= b[j] * row[j] * fk
                continue
            for ln in range(n_lines):
                sseg[n_on, ln] = seg_i[ln]
                ssx[n_on, ln] = seg_s[ln]
            slot[k] = n_on
            kon[n_on] = k
            n_on += 1
        # ---- mode shapes under the slots, in one sweep with the rail displacement of q_hat
        # (the table) or with the point compliance and the predictor's modal force
        for ia in range(n_on):
            ka = kon[ia]
            if n_lines == 1:
                c = line_c[0, sseg[ia, 0]]
                sx = ssx[ia, 0]
                if table:
                    s = 0.0
                    for j in range(n_m):
                        pj = c[0, j] + sx * (c[1, j] + sx * (c[2, j] + sx * c[3, j]))
                        phi[ia, j] = pj
                        s += pj * q_hat[j]
                    wm[ia] = s
                    continue
                g = 0.0
                pk = P[ka]
                for j in range(n_m):
                    pj = c[0, j] + sx * (c[1, j] + sx * (c[2, j] + sx * c[3, j]))
                    phi[ia, j] = pj
                    g += pj * pj * b[j]
                    fmod[j] += pj * pk
                Gd[ka] = g
            else:
                for ln in range(n_lines):
                    tseg[ln] = sseg[ia, ln]
                    tsx[ln] = ssx[ia, ln]
                shape_row(line_c, tseg, tsx, row)
                g = 0.0
                pk = P[ka]
                for j in range(n_m):
                    pj = row[j]
                    phi[ia, j] = pj
                    g += pj * pj * b[j]
                    fmod[j] += pj * pk
                Gd[ka] = g
            # with the wheel ahead on the same vehicle: their compliance, for the Newton step
            ip = wheel_ahead_slot(ia, kon, wheel_veh)
            if ip >= 0:
                g = 0.0
                for j in range(n_m):
                    g += phi[ia, j] * b[j] * phi[ip, j]
                Gn[ka] = g
        if table:
            if not cross_compliance(cross, kon, sseg, ssx, n_on, speed * t1, Wt, pair_seg, pair_d0,
                                    pair_poly):
                return 2, n + 1
            for ia in range(n_on):
                Gd[kon[ia]] = Wt[ia, ia]
                ip = wheel_ahead_slot(ia, kon, wheel_veh)
                if ip >= 0:
                    Gn[kon[ia]] = Wt[ia, ip]
        # ---- residual flexibility between the wheels on the residual line, only when the
        # correction is coupled into the contact
        coupled = couple and residual_between_wheels(res_G, wheel_veh, wheel_F, n_rl, rl, rj0,
                                                     rw, Gw, wres)
        # ---- vehicle predictor
        predict_vehicles(veh_ndof, veh_M, veh_C, veh_Kinv, veh_fg, dt, u, v, a, u_hat, rhs)
        # ---- Newton iteration on the contact forces
        it = 0
        dmax_prev = 0.0
        refactor = True
        converged = True
        for k in range(n_w):
            if wheel_veh[k] >= 0:
                converged = False
        while it < max_iter and not converged:
            it += 1
            # rail displacement under each wheel for the current P
            if not table:
                for j in range(n_m):
                    q_it[j] = q_hat[j] - b[j] * fmod[j]
                for ia in range(n_on):
                    s = 0.0
                    for j in range(n_m):
                        s += phi[ia, j] * q_it[j]
                    wm[ia] = s
            if table:
                for ib in range(n_on):
                    pon[ib] = P[kon[ib]]
            for k in range(n_w):
                sl = slot[k]
                wk = 0.0
                if sl >= 0:
                    wk = wm[sl]
                    if table:
                        for ib in range(n_on):
                            wk -= Wt[sl, ib] * pon[ib]
                ia = rpos[k]
                if coupled and ia >= 0 and wheel_veh[k] >= 0:
                    wk += wres[k]
                    for ib in range(n_rl):
                        kb = rl[ib]
                        if wheel_veh[kb] >= 0:
                            wk -= Gw[ia, ib] * P[kb]
                w[k] = wk
            # contact residual and its tangent
            dmax = 0.0
            for iv in range(n_v):
                nwv = veh_nw[iv]
                for ii in range(nwv):
                    k = veh_wheels[iv, ii]
                    dk = wheel_dof[k]
                    uk = u_hat[iv, dk]
                    for jj in range(nwv):
                        kk = veh_wheels[iv, jj]
                        uk += veh_Kinv[iv, dk, wheel_dof[kk]] * P[kk]
                    delta = w[k] + r[n + 1, k] - uk
                    dl[k] = delta
                    R[k] = P[k] - hertz_force(delta, wheel_G[k], wheel_nc[k])
                    Hd[k] = hertz_tangent(delta, wheel_G[k], wheel_nc[k])
            if coupled:
                # one step over every contact wheel (the residual couples the vehicles)
                dmax = coupled_step(refactor, P, veh_Kinv, wheel_veh, wheel_dof, wheel_G, wheel_nc,
                                    Gd, rpos, Gw, dl, dP, cw, Jg, rg, zw, dz)
            else:
                # per-vehicle Newton steps
                for iv in range(n_v):
                    nwv = veh_nw[iv]
                    for ii in range(nwv):
                        k = veh_wheels[iv, ii]
                        for jj in range(nwv):
                            kk = veh_wheels[iv, jj]
                            J[ii, jj] = Hd[k] * veh_Kinv[iv, wheel_dof[k], wheel_dof[kk]]
                        J[ii, ii] += 1.0 + Hd[k] * Gd[k]
                        if ii > 0:
                            J[ii, ii - 1] += Hd[k] * Gn[k]
                        if ii < nwv - 1:
                            J[ii, ii + 1] += Hd[k] * Gn[veh_wheels[iv, ii + 1]]
                        rj[ii] = -R[k]
                    solve_small(J, rj, nwv)
                    for ii in range(nwv):
                        k = veh_wheels[iv, ii]
                        pn = P[k] + rj[ii]
                        if pn < 0.0:
                            pn = 0.0
                        d = pn - P[k]
                        dP[k] = d
                        P[k] = pn
                        if abs(d) > dmax:
                            dmax = abs(d)
            # the chord is as good as Newton once the forces hardly move (H' ~ P^(1/3))
            refactor = dmax > 0.01 * p_ref
            # linear convergence at rate rho: the remaining error is ~ rho/(1-rho) * dmax
            if dmax <= tol * p_ref:
                converged = True
            elif it > 1 and dmax < 0.5 * dmax_prev:
                rho = dmax / dmax_prev
                if rho / (1.0 - rho) * dmax <= tol * p_ref:
                    converged = True
            dmax_prev = dmax
            if not table:
                for ia in range(n_on):
                    d = dP[kon[ia]]
                    if d != 0.0:
                        for j in range(n_m):
                            fmod[j] += phi[ia, j] * d
        if not converged:
            out_iter[n + 1] = it
            return 1, n + 1
        out_iter[n + 1] = it
        # ---- final states for the converged P; Newmark updates
        if table:
            for ia in range(n_on):
                pk = P[kon[ia]]
                for j in range(n_m):
                    fmod[j] += phi[ia, j] * pk
        for j in range(n_m):
            qn = q_hat[j] - b[j] * fmod[j]
            an = a0 * (qn - q[j]) - a2 * qd[j] - qdd[j]
            qdj = qd[j] + 0.5 * dt * (qdd[j] + an)
            qd[j] = qdj
            qdd[j] = an
            q[j] = qn
            # the next step's predictor in the same sweep
            q_hat[j] = b[j] * (a0 * qn + a2 * qdj + an + cdamp[j] * (a1 * qn + qdj))
            fmod[j] = 0.0
        update_vehicles(veh_ndof, veh_Kinv, veh_nw, veh_wheels, wheel_dof, P, dt, u_hat, u, v, a)
        for iv in range(n_v):
            out_car_acc[n + 1, iv] = a[iv, veh_body[iv]]
        for o in range(n_obs):
            sd = 0.0
            sa = 0.0
            for j in range(n_m):
                sd += obs_phi[o, j] * q[j]
                sa += obs_phi[o, j] * qdd[j]
            out_obs_d[n + 1, o] = sd - residual_output(res_obs, o, rl, n_rl, rj0, rw, P,
                                                        wheel_veh, wheel_F)
            out_obs_a[n + 1, o] = sa
        for s_ in range(n_s):
            ss = 0.0
            for j in range(n_m):
                ss += stress_phi[s_, j] * q[j]
            out_stress[n + 1, s_] = ss - residual_output(res_stress, s_, rl, n_rl, rj0, rw, P,
                                                          wheel_veh, wheel_F)
        for k in range(n_w):
            out_P[n + 1, k] = P[k] if wheel_veh[k] >= 0 else wheel_F[k]
        if store_q:
            for j in range(n_m):
                out_q[n + 1, j] = q[j]
                out_qd[n + 1, j] = qd[j]
    return 0, n_steps
