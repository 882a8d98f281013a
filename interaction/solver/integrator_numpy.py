"""The plain-numpy twin of the time integrator (:func:`interaction.solver.integrator.run`).

The same Newmark step with the same contact iteration, vectorised per step with numpy and a
dense Jacobian over all contact wheels; the iteration reads the rail displacements
``w = Phi_w q_hat - W P`` with the modal cross-compliance ``W = Phi_w diag(b) Phi_w^T`` formed
from the mode shapes under the wheels at every step (the compiled loop reads it from a table
or sweeps over the modes instead). The reference the compiled kernel is tested against (to
rounding) and measured against in ``benchmarks/bench_interaction.py``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .integrator_steps import modal_flexibility
from .residual import stencil_weights

__all__ = ["run_numpy"]


def run_numpy(grid, modal, track, residual, vehicles, wheels, control, out):
    """Plain-numpy twin of :func:`interaction.solver.integrator.run`, with its arguments (same
    step, vectorised per step; dense Jacobian over all contact wheels; ``track.cross`` is not
    read, ``W`` is formed from the mode shapes).  Reference for the speed benchmark and a
    cross-check."""
    dt, n_steps, x_front0, speed = grid.dt, grid.n_steps, grid.x_front0, grid.speed
    omega, xi, obs_phi, stress_phi = modal.omega, modal.xi, modal.obs_phi, modal.stress_phi
    line_x, line_c, line_npts = track.line_x, track.line_c, track.line_npts
    res_x, res_G, res_obs, res_stress = residual.x, residual.G, residual.obs, residual.stress
    veh_ndof, veh_M, veh_C, veh_Kinv = vehicles.ndof, vehicles.M, vehicles.C, vehicles.Kinv
    veh_fg, veh_body, veh_u0 = vehicles.fg, vehicles.body, vehicles.u0
    wheel_veh, wheel_dof, wheel_off = wheels.veh, wheels.dof, wheels.off
    wheel_G, wheel_nc, wheel_F, P0, r = wheels.G, wheels.nc, wheels.F, wheels.P0, wheels.r
    tol, p_ref, max_iter, store_q = control.tol, control.p_ref, control.max_iter, control.store_q
    out_obs_d, out_obs_a, out_stress, out_car_acc = out.obs_d, out.obs_a, out.stress, out.car_acc
    out_P, out_iter, out_q, out_qd = out.P, out.iterations, out.q, out.qd
    n_m = omega.shape[0]
    n_v = veh_ndof.shape[0]
    a0, a1, a2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
    cdamp = 2.0 * xi * omega
    b = modal_flexibility.py_func(omega, xi, dt)
    q, qd, qdd = np.zeros(n_m), np.zeros(n_m), np.zeros(n_m)
    u, v, a = veh_u0.copy(), np.zeros_like(veh_u0), np.zeros_like(veh_u0)
    c = np.flatnonzero(wheel_veh >= 0)
    mf = np.flatnonzero(wheel_veh < 0)
    cv, cd = wheel_veh[c], wheel_dof[c]
    same = cv[:, None] == cv[None, :]
    # consecutive wheels of a vehicle (a bogie's axles): their modal compliance joins the
    # per-vehicle Newton Jacobian, as in run
    pair = same & (np.abs(c[:, None] - c[None, :]) == 1)
    A = np.where(same, veh_Kinv[cv[:, None], cd[:, None], cd[None, :]], 0.0)
    # Kinv[:, :, wheel dofs] per contact wheel, to add P to every vehicle DOF
    Kw = veh_Kinv[cv, :, cd]                      # (n_c, nd_max): column of wheel k in its vehicle
    P = P0.copy()
    P_prev = P0.copy()
    out_P[0] = np.where(wheel_veh >= 0, P0, wheel_F)
    for o in (out_obs_d, out_obs_a, out_stress, out_car_acc, out_iter):   # q = 0, at rest
        o[0] = 0
    if store_q:
        out_q[0], out_qd[0] = 0.0, 0.0
    Gc, ncc = wheel_G[c], wheel_nc[c]
    n_res = res_x.shape[0]
    force = np.where(wheel_veh >= 0, 0.0, wheel_F)     # the moving forces' part of the loads
    for n in range(n_steps):
        xw = x_front0 + speed * (n + 1) * dt + wheel_off
        if n_res:
            j0, wt = stencil_weights(res_x, xw)
            wt[j0 < 0] = 0.0
            idx = np.maximum(j0, 0)[:, None] + np.arange(4)            # (n_w, 4)
            if res_G.size:
                Gall = np.einsum("ap,apbq,bq->ab", wt, res_G[idx[:, :, None, None], idx[None, None]], wt)
                Gcc = Gall[np.ix_(c, c)]
                wres = -Gall[c] @ force
            else:
                Gcc, wres = np.zeros((c.size, c.size)), np.zeros(c.size)
            Gy = [np.einsum("ap,oap->oa", wt, R[:, idx]) for R in (res_obs, res_stress)]
        else:
            Gcc, wres, Gy = np.zeros((c.size, c.size)), np.zeros(c.size), None
        phi = np.zeros((xw.size, n_m))
        for ln in range(line_x.shape[0]):
            xs = line_x[ln, : line_npts[ln]]
            on_l = (xw >= xs[0]) & (xw <= xs[-1])
            i = np.clip(np.searchsorted(xs, xw[on_l], side="right") - 1, 0, xs.size - 2)
            s = (xw[on_l] - xs[i])[:, None]
            cc = line_c[ln, i]
            phi[on_l] += cc[:, 0] + s * (cc[:, 1] + s * (cc[:, 2] + s * cc[:, 3]))
        q_hat = b * (a0 * q + a2 * qd + qdd + cdamp * (a1 * q + qd)) - b * (phi[mf].T @ wheel_F[mf])
        rhs = veh_fg + np.einsum("vij,vj->vi", veh_M, a0 * u + a2 * v + a) \
            + np.einsum("vij,vj->vi", veh_C, a1 * u + v)
        u_hat = np.einsum("vij,vj->vi", veh_Kinv, rhs)
        phic = phi[c]
        w0 = phic @ q_hat
        Wc = (phic * b) @ phic.T                  # the modal cross-compliance of the wheels
        Gd = np.diag(Wc)
        Pc, Pp = P[c], P_prev[c]
        P_prev[c] = Pc
        pg = 2.0 * Pc - Pp
        Pc = np.where((Pc > 0) & (pg > 0), pg, Pc)
        it, converged, dmax_prev, lu, refactor = 0, c.size == 0, 0.0, None, True
        coupled = bool(n_res) and res_G.size > 0 and bool(np.any(j0[c] >= 0))
        while it < max_iter and not converged:
            it += 1
            w = w0 - Wc @ Pc + wres - Gcc @ Pc
            delta = w + r[n + 1, c] - (u_hat[cv, cd] + A @ Pc)
            pos = delta > 0
            dpos = np.where(pos, delta, 0.0)
            H = ncc * (dpos / Gc) ** 1.5
            Hd = 1.5 * ncc * np.sqrt(dpos) / Gc**1.5
            if not coupled:
                J = np.eye(c.size) + Hd[:, None] * (A + np.diag(Gd) + np.where(pair, Wc, 0.0))
                step = np.linalg.solve(J, -(Pc - H))
            else:   # compression form, as in run
                z = np.where(Pc > 0, (np.maximum(Pc, 0.0) / ncc) ** (2 / 3), 0.0)
                if refactor:
                    dPdz = 1.5 * ncc * np.sqrt(z)
                    lu = scipy.linalg.lu_factor(np.diag(Gc) + (A + np.diag(Gd) + Gcc) * dPdz[None, :])
                zn = np.maximum(z + scipy.linalg.lu_solve(lu, delta - Gc * z), 0.0)
                step = ncc * zn**1.5 - Pc
            Pn = np.maximum(Pc + step, 0.0)
            dP = Pn - Pc
            Pc = Pn
            dmax = np.abs(dP).max()
            refactor = dmax > 0.01 * p_ref
            converged = dmax <= tol * p_ref
            if not converged and it > 1 and dmax < 0.5 * dmax_prev:
                rho = dmax / dmax_prev
                converged = rho / (1.0 - rho) * dmax <= tol * p_ref
            dmax_prev = dmax
        out_iter[n + 1] = it
        if not converged:
            return 1, n + 1
        P[c] = Pc
        qn = q_hat - b * (phic.T @ Pc)
        an = a0 * (qn - q) - a2 * qd - qdd
        qd, qdd, q = qd + 0.5 * dt * (qdd + an), an, qn
        un = u_hat.copy()
        np.add.at(un, cv, Kw * Pc[:, None])
        an_v = a0 * (un - u) - a2 * v - a
        v, a, u = v + 0.5 * dt * (a + an_v), an_v, un
        out_car_acc[n + 1] = a[np.arange(n_v), veh_body]
        loads = np.where(wheel_veh >= 0, P, wheel_F)
        out_obs_d[n + 1] = obs_phi @ q
        out_obs_a[n + 1] = obs_phi @ qdd
        out_stress[n + 1] = stress_phi @ q
        if Gy is not None:
            out_obs_d[n + 1] -= Gy[0] @ loads
            out_stress[n + 1] -= Gy[1] @ loads
        out_P[n + 1] = loads
        if store_q:
            out_q[n + 1], out_qd[n + 1] = q, qd
    return 0, n_steps
