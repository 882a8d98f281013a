"""The linear moving-load passage (interaction.solver.moving_load) against independent solutions."""

import itertools
import warnings

import numpy as np
import pytest
import scipy.linalg

import interaction as ia
from interaction.solver.envelopes import twist_operator
from interaction.solver.moving_load import moving_load_passage, recursion_coefficients
from interaction.solver.moving_load_peaks import _reduce, _reduce_numpy
from interaction.solver.moving_load_recursion import _recur, _recur_numpy, step_coefficients
from interaction.solver.moving_load_stations import (
    _spread_loads,
    _spread_loads_numpy,
    cardinal_band,
    kept_modes,
)
from interaction.solver.track_lines import line_coefficients

# a 20 m simply supported beam, f1 = 3.93 Hz
L, EI, MU = 20.0, 1e10, 1e4


def beam(n_modes=10, damping=0.0, static_correction=True, n_pts=None):
    return ia.ModalBridge.simply_supported(L=L, EI=EI, mass_per_m=MU, n_modes=n_modes,
                                           damping=damping, static_correction=static_correction,
                                           n_pts=n_pts)


# ------------------------------------------------------------------ the recursion itself
def test_coefficients_match_the_matrix_exponential():
    """Chopra Table 5.2.1 against expm of the augmented state (q, v, p, dp/dt): 1e-10."""
    for z in (0.0, 0.02, 0.3):
        for wdt in np.logspace(-2, 1, 13):
            w, dt = 7.0, wdt / 7.0
            co = recursion_coefficients(np.array([w]), np.array([z]), dt)[:, 0]
            M = np.array([[0, 1, 0, 0], [-w**2, -2 * z * w, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0.0]])
            E = scipy.linalg.expm(M * dt)
            ref = [E[0, 0], E[0, 1], E[0, 2] - E[0, 3] / dt, E[0, 3] / dt,
                   E[1, 0], E[1, 1], E[1, 2] - E[1, 3] / dt, E[1, 3] / dt]
            scale = np.array([1, dt, dt**2, dt**2, w**2 * dt, 1, dt, dt])
            np.testing.assert_allclose(co / scale, np.array(ref) / scale, rtol=0, atol=1e-10,
                                       err_msg=f"zeta={z}, w dt={wdt}")


@pytest.mark.parametrize("force", ["linear", "cubic"])
def test_recursion_is_exact_for_a_ramp(force):
    """SDOF from rest under p = b t: u = b/w^2 [t - 2z/w + e^(-z w t)(2z/w cos + (2z^2-1)/wd sin)];
    both force interpolations are exact for it (the cubic through a line is the line)."""
    w, z, b, dt, n = 2 * np.pi * 3.0, 0.05, 2.0, 0.013, 2000
    t = np.arange(n) * dt
    F = -(b * np.arange(n + 1) * dt)[:, None]  # the force of loads pushing down: p = -F
    coef = step_coefficients(np.array([w]), np.array([z]), dt, force)
    state = np.zeros((7, 1))
    state[4, 0] = 1.0
    dq, qdd, q, qs, a = (np.full((n, 1), np.nan) for _ in range(5))
    _recur(coef, np.array([w**2]), np.array([2 * z * w]), F, state, np.ones((1, 1)), dq, qdd,
           q, qs, a)
    wd = w * np.sqrt(1 - z**2)
    u = b / w**2 * (t - 2 * z / w + np.exp(-z * w * t) * (2 * z / w * np.cos(wd * t)
                                                           + (2 * z**2 - 1) / wd * np.sin(wd * t)))
    err = np.abs(q[:, 0] - u).max() / np.abs(u).max()
    assert err < 1e-10, err


def test_cubic_recursion_is_exact_for_a_cubic_force():
    """p = t**3 from rest: the cubic recursion against the matrix exponential of the augmented
    state (q, v, p and its three derivatives) at every step; the linear one errs visibly."""
    w, z, dt, n = 2 * np.pi * 2.0, 0.02, 0.02, 300
    t = np.arange(n + 1) * dt
    M = np.zeros((6, 6))
    M[0, 1], M[1, 0], M[1, 1], M[1, 2] = 1.0, -w**2, -2 * z * w, 1.0
    M[2, 3], M[3, 4], M[4, 5] = 1.0, 1.0, 1.0
    x0 = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 6.0])    # the third derivative of t**3
    ref = np.array([scipy.linalg.expm(M * tt) @ x0 for tt in t[:n]])[:, 0]
    errs = {}
    for force in ("cubic", "linear"):
        coef = step_coefficients(np.array([w]), np.array([z]), dt, force)
        state = np.zeros((7, 1))
        state[4, 0] = 1.0
        bufs = [np.full((n, 1), np.nan) for _ in range(5)]
        _recur(coef, np.array([w**2]), np.array([2 * z * w]), -(t**3)[:, None], state,
               np.ones((1, 1)), *bufs)
        errs[force] = np.abs(bufs[2][:, 0] - ref).max() / np.abs(ref).max()
    # measured: cubic 2.6e-14, linear 5.6e-6 (w dt = 0.25)
    assert errs["cubic"] < 1e-11 and errs["linear"] > 1e-6, errs


def test_kernels_match_their_numpy_twins():
    rng = np.random.default_rng(3)
    nm, nb = 7, 40
    w = rng.uniform(2, 200, nm)
    z = rng.uniform(0, 0.1, nm)
    coef = step_coefficients(w, z, 1e-3, "cubic")
    rows = rng.normal(size=(3, nm))
    for dt in (np.float64, np.float32):
        F = rng.normal(size=(nb + 1, nm)).astype(dt)
        outs = []
        for fn in (_recur, _recur_numpy):
            state = np.zeros((7, nm))
            state[4, 0] = 1.0
            bufs = [np.full((nb, nm), np.nan, dtype=dt) for _ in range(2)]
            bufs += [np.full((nb, 3), np.nan) for _ in range(3)]
            for blk in (slice(0, 20), slice(20, nb)):                    # two blocks
                Fb = F[blk.start:blk.stop + 1]                           # and the next step's
                fn(coef, w**2, 2 * z * w, Fb, state, rows, *(b[blk] for b in bufs))
            outs.append(bufs + [state])
        for a, b in zip(*outs):
            np.testing.assert_allclose(a, b, rtol=1e-13 if dt is np.float64 else 1e-6, atol=1e-12)
    # the loads spread on two rails of different stations, and on the residual stations
    xr = np.stack([np.linspace(0, 30, 41)] * 2)
    eye = np.broadcast_to(np.eye(41), (2, 41, 41))
    X, C, npts = line_coefficients(xr, eye, np.array([0.4, 0.6]))
    X2, C2, npts2 = line_coefficients(np.stack([np.linspace(0, 30, 41), np.linspace(-1, 31, 41)]),
                                      eye, np.array([0.4, 0.6]))
    for X_, C_, n_ in ((X, C, npts), (X2, C2, npts2)):
        col0 = np.concatenate([[0], np.cumsum(n_)[:-1]]).astype(np.int64)
        xf = np.linspace(-5.0, 40.0, 57)
        ax, P = np.array([0.0, -2.5, -7.1]), np.array([1e5, 2e5, 1.5e5])
        rx = np.linspace(0, 30, 16)
        res = []
        lo, hi = cardinal_band(C_)
        assert (hi - lo).min() < 41            # the band leaves out the far stations
        for fn in (_spread_loads, _spread_loads_numpy):
            s, r = np.full((xf.size, int(n_.sum())), np.nan), np.full((xf.size, rx.size), np.nan)
            fn(xf, ax, P, X_, C_, n_, col0, rx, s, r, lo, hi)
            res.append((s, r))
        np.testing.assert_allclose(res[0][0], res[1][0], rtol=0, atol=1e-9)
        np.testing.assert_allclose(res[0][1], res[1][1], rtol=0, atol=1e-9)


def test_reduce_matches_its_numpy_twin():
    """The envelope fold, over two blocks, with and without the peak refinement; without it,
    the plain maxima of the samples."""
    n_st, npt = 12, 6
    x = np.linspace(0.0, 10.0, npt)
    idx, j0, w = twist_operator(x, 3.0)
    rng = np.random.default_rng(0)
    data = [[rng.normal(size=(30, n_st)) for _ in range(3)] + [rng.normal(size=(30, npt))]
            for _ in range(2)]
    for refine in (False, True):
        outs = []
        for fn, scale in ((_reduce, 0.0), (_reduce_numpy, 0.0), (_reduce, 0.9), (_reduce_numpy, 0.9)):
            env, tenv = np.full((5, n_st), -np.inf), np.full((5, n_st), -7.0)
            prev, tprev = np.zeros((2, 3, n_st)), np.zeros((2, idx.size))
            tmax, tmax_t = np.full(idx.size, -1.0), np.full(idx.size, -7.0)
            for m0, (Y, Ys, Aa, U) in zip((0, 30), data):
                U = U if scale == 0 else np.full((30, npt), np.nan)
                fn(Y, Ys, Aa, U, m0, idx, j0, w, env, tenv, prev, tmax, tmax_t, tprev, scale, refine)
            outs.append((env, tenv, tmax, tmax_t))
        for pair in (outs[:2], outs[2:]):
            for a, b in zip(*pair):
                np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)  # the twist summed in another order
        assert (outs[0][1] >= 0).all() and (outs[0][3] >= 0).all()
        Y = np.concatenate([d[0] for d in data])
        Aa = np.concatenate([d[2] for d in data])
        if not refine:
            np.testing.assert_array_equal(outs[0][0][0], Y.max(0))
            np.testing.assert_array_equal(outs[0][0][1], -Y.min(0))
            np.testing.assert_array_equal(outs[0][0][4], np.abs(Aa).max(0))
        else:                          # the parabola's peak is never below the samples
            assert (outs[0][0][0] >= Y.max(0)).all() and (outs[0][0][4] >= np.abs(Aa).max(0)).all()


def test_fold_over_many_blocks_of_a_growing_oscillation_sweeps_what_counts():
    """A resonance building up over ten blocks (two tones, the amplitude growing, noise): each
    block raises most envelopes, and within a block the fold refines only the samples that
    can reach its maximum; the result is the numpy twin's, which refines every sample."""
    n_st, npt, nb = 8, 4, 16
    x = np.linspace(0.0, 6.0, npt)
    idx, j0, w = twist_operator(x, 3.0)
    rng = np.random.default_rng(3)
    t = np.arange(10 * nb)[:, None]
    ph = rng.uniform(0, 2 * np.pi, size=(2, n_st))
    sig = (t / t.size) * (np.sin(2 * np.pi * t / 9.3 + ph[0]) + 0.3 * np.sin(2 * np.pi * t / 3.1 + ph[1]))
    sig += 0.01 * rng.normal(size=sig.shape)
    outs = []
    for fn in (_reduce, _reduce_numpy):
        env, tenv = np.full((5, n_st), -np.inf), np.zeros((5, n_st))
        prev, tprev = np.zeros((2, 3, n_st)), np.zeros((2, idx.size))
        tmax, tmax_t = np.full(idx.size, -1.0), np.zeros(idx.size)
        for m0 in range(0, t.size, nb):
            Y = sig[m0:m0 + nb]
            fn(Y, 0.5 * Y, -Y, Y[:, :npt], m0, idx, j0, w, env, tenv, prev, tmax, tmax_t, tprev,
               0.0, True)
        outs.append((env, tenv, tmax, tmax_t))
    for a, b in zip(*outs):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=0)
    late = outs[0][1][0] > 5 * nb            # the maxima come late: the later blocks raised them
    assert late.mean() > 0.5


def test_kept_modes_sums_only_the_modes_within_the_bound():
    """The modes left out are the largest smallest-bound-first set whose summed bound stays
    within ``tol * scale``: the same set and bound as summing every mode in that order."""
    rng = np.random.default_rng(5)
    shapes = rng.normal(size=(40, 300)) * np.logspace(0, -6, 300)
    peak = rng.uniform(0.1, 1.0, 300)
    At = np.abs(shapes.T) * peak[:, None]
    order = np.argsort(At.max(axis=1), kind="stable")
    worst = np.cumsum(At[order], axis=0).max(axis=1)
    for tol in (0.0, 1e-7, 1e-4, 1e-2, 0.9):
        n_drop = int(np.searchsorted(worst, tol, side="right"))
        keep, bound = kept_modes(peak, shapes, 1.0, tol)
        np.testing.assert_array_equal(keep, np.sort(order[n_drop:]))
        assert bound == (worst[n_drop - 1] if n_drop else 0.0) and bound <= tol
        keep2, bound2 = kept_modes(peak, shapes, 1.0, tol, colmax=np.abs(shapes).max(axis=0))
        np.testing.assert_array_equal(keep2, keep)
        assert bound2 == bound
    assert 0 < kept_modes(peak, shapes, 1.0, 1e-4)[0].size < 300


def test_peak_refinement_of_a_sampled_sine():
    """A sine sampled at 8 per period, any phase: the sampled peak errs by up to
    1 - cos(pi/8) = 7.6e-2, the refined one by 8.5e-3 (the parabola's O((w dt)^4) error, worst
    with the peak half-way), its time by < 2 % of the period; at 10 per period 3.5e-3 (the
    default stride), at 20 per period 2.3e-4."""
    for n_per, tol in ((8, 9e-3), (10, 3.6e-3), (20, 2.4e-4)):
        errs, terrs = [], []
        for ph in np.linspace(0, 1, 37):
            tt = np.arange(3 * n_per)
            a = np.sin(2 * np.pi * (tt + ph) / n_per)[:, None]
            env, tenv = np.full((5, 1), -np.inf), np.zeros((5, 1))
            prev = np.zeros((2, 3, 1))
            none = np.zeros(0, dtype=np.int64)
            _reduce(a, a, a, np.zeros((a.shape[0], 0)), 0, none, none, np.zeros((0, 4)), env, tenv,
                    prev, np.zeros(0), np.zeros(0), np.zeros((2, 0)), 0.0, True)
            errs.append(abs(env[0, 0] - 1))
            t_peak = (n_per / 4 - ph) % n_per          # sin's maximum, in samples
            terrs.append(min(abs(tenv[0, 0] - t_peak - k * n_per) for k in range(-3, 4)) / n_per)
        assert max(errs) < tol and max(terrs) < 0.02, (n_per, max(errs), max(terrs))


# ------------------------------------------------------- Fryba's series (independent)
def fryba_midspan(t, v, axle_x, P, n_terms=61):
    """Mid-span deflection of an undamped SS beam under constant forces moving at v (Fryba 1972,
    "Vibration of Solids and Structures under Moving Loads", ch. 1, eq. 1.19 with no damping):
    w = w0 sum_j sin(j pi x/L) / (j^2 (j^2 - a^2)) [sin(j W t) - (a/j) sin(w_j t)],
    W = pi v / L, a = W / w_1, w0 = 2 P L^3 / (pi^4 EI); free vibration once the force has left.
    Positive down. ``axle_x``: distances behind the leading axle (>= 0). The terms fall as
    j^-4: 61 of them leave 2e-6 of the sum."""
    j = np.arange(1, n_terms + 1, dtype=float)
    w1 = (np.pi / L) ** 2 * np.sqrt(EI / MU)
    wj = j**2 * w1
    W = np.pi * v / L
    Om = j * W
    T = L / v
    out = np.zeros_like(t)
    for a, Pk in zip(axle_x, P):
        tau = (t - a / v)[:, None]
        amp = 2 * Pk / (MU * L) / (wj**2 - Om**2)
        on = (tau >= 0) & (tau <= T)
        q_on = amp * (np.sin(Om * tau) - Om / wj * np.sin(wj * tau))
        qT = amp * (np.sin(Om * T) - Om / wj * np.sin(wj * T))
        vT = amp * (Om * np.cos(Om * T) - Om * np.cos(wj * T))
        q_off = qT * np.cos(wj * (tau - T)) + vT / wj * np.sin(wj * (tau - T))
        q = np.where(on, q_on, np.where(tau > T, q_off, 0.0))
        out += q @ np.sin(j * np.pi / 2)
    return out


@pytest.mark.parametrize("case", ["single", "hslm_a1"])
def test_midspan_deflection_against_frybas_series(case):
    b = beam(n_modes=12)
    if case == "single":
        train, v, dt = ia.Train.moving_forces([0.0], [1e5]), 30.0, 5e-4
    else:
        train, v, dt = ia.Train.load("hslm_a1"), 70.0, 1e-3
    env = moving_load_passage(b, train, v, dt=dt, t_after=0.5, dtype=np.float64)
    ref = fryba_midspan(env.t, v, -train.force_x, train.forces)
    y = -env.obs_disp[:, 0]
    err_hist = np.abs(y - ref).max() / np.abs(ref).max()
    err_max = abs(y.max() / ref.max() - 1)
    # the whole-deck envelope at the mid-span station, float32 GEMM
    env32 = moving_load_passage(b, train, v, dt=dt, t_after=0.5)
    mid = int(np.argmin(np.abs(b.rail_x[0] - L / 2)))
    err_env = abs(-env32.disp_min[0, mid] / ref.max() - 1)
    # measured: one force (dt 0.5 ms) 4.8e-6, 5.7e-7, 4.0e-7; HSLM-A1 (dt 1 ms: 7 cm of travel,
    # the sampling of the axles' passages) 5.0e-5, 4.9e-5, 4.9e-5. The brief: 0.5 %
    assert err_hist < 2e-4 and err_max < 2e-4 and err_env < 2e-4, (err_hist, err_max, err_env)


def test_hslm_resonance_speed_near_n0_D_over_i():
    """HSLM-A1 (D = 18 m) on a 20 m beam of n0 = 3.93 Hz: the first resonance at n0 D."""
    b = beam(n_modes=3, damping=0.01)
    train = ia.Train.load("hslm_a1")
    n0 = float(b.freq_hz[0])
    v_res = n0 * 18.0
    speeds = np.linspace(0.85, 1.15, 25) * v_res
    acc = [moving_load_passage(b, train, v, t_after=0.0).acc_max.max() for v in speeds]
    v_peak = speeds[int(np.argmax(acc))]
    assert abs(v_peak / v_res - 1) < 0.025, (v_peak, v_res)
    assert max(acc) > 3 * min(acc)


def test_step_and_refinement_against_a_fine_step_on_a_beam():
    """The defaults (the cubic force at 10 steps per period of a 30 Hz content limit, every
    step sampled and refined) and the linear force at 20 (every 2nd step sampled, refined)
    against the linear force at 80 steps per period, every step: HSLM-A1 at 70 m/s on the
    beam, modes 3.9 and 15.7 Hz (the steps as the reference girder's, whose modes reach 30 Hz). Every whole-deck maximum within 1e-3, and the refinement is
    what keeps the acceleration there (unrefined at the same sampling its error is larger)."""
    b = beam(n_modes=2, damping=0.01)
    train = ia.Train.load("hslm_a1")
    kw = dict(dtype=np.float64, t_after=0.5, cutoff_hz=30.0)
    ref = moving_load_passage(b, train, 70.0, dt=1 / 2400, stride=1, force="linear",
                              **kw).deck_maxima()
    for force, dt in (("cubic", 1 / 300), ("linear", 1 / 600)):
        got = moving_load_passage(b, train, 70.0, force=force, dt=dt, **kw)
        raw = moving_load_passage(b, train, 70.0, force=force, dt=dt, refine=False,
                                  **kw).deck_maxima()
        assert got.meta["stride"] == {"cubic": 1, "linear": 2}[force]
        d = got.deck_maxima()
        errs = {k: abs(d[k].value / ref[k].value - 1) for k in ("deck_acc_max", "deflection_max",
                                                                 "phi_dyn_max")}
        assert max(errs.values()) < 1e-3, (force, errs)
        assert errs["deck_acc_max"] <= abs(raw["deck_acc_max"].value / ref["deck_acc_max"].value - 1)


# -------------------------------------------------------------------------------- crawl
def test_phi_dyn_vanishes_at_crawl():
    b = beam(n_modes=8, damping=0.01)
    train = ia.Train.moving_forces([0.0, 3.0], [1e5, 1e5])
    mid = int(np.argmin(np.abs(b.rail_x[0] - L / 2)))
    phis, whole = [], []
    for v in (4.0, 2.0, 1.0, 0.5, 0.25):          # 2 cm of travel per step
        env = moving_load_passage(b, train, v, dt=0.02 / v, t_after=0.0, dtype=np.float64)
        phis.append(abs(env.phi_dyn()[0][0, mid]))
        whole.append(env.deck_maxima()["phi_dyn_disp_max"].value)
    # measured: 1.2e-2, 3.7e-3, 3.5e-4, 2.9e-5, 1.6e-6 at mid-span; the whole deck 7.2e-6 at 0.25
    assert all(a > b for a, b in itertools.pairwise(phis)), phis
    assert phis[-1] < 1e-5 and abs(whole[-1]) < 2e-5 and whole[0] < 0.02, (phis, whole)


# --------------------------------------------------------------------------------- twist
def test_twist_operator_on_a_sine():
    x = np.linspace(0.0, L, 401)
    idx, j0, w = twist_operator(x, 3.0)
    u = np.sin(np.pi * x / L)
    t = (w * u[j0[:, None] + np.arange(4)]).sum(1) - u[idx]
    exact = np.sin(np.pi * (x[idx] + 3.0) / L) - u[idx]
    assert np.abs(t - exact).max() < 1e-7 and x[idx[-1]] == pytest.approx(L - 3.0)


def test_twist_of_a_torsional_mode():
    """Two rails, one mode with w_0 - w_1 = a sin(pi x / L): twist = |q| a (sin(pi(x+3)/L) -
    sin(pi x/L)) s / b, b the rail spacing."""
    x = np.linspace(0.0, L, 401)
    a = 0.7
    shape = 0.5 * a * np.sin(np.pi * x / L)
    br = ia.ModalBridge(freq_hz=[6.0], damping_ratio=[0.02], rail_x=np.stack([x, x]),
                        rail_phi=np.stack([shape, -shape])[..., None] * 1e-2)
    train = ia.Train.moving_forces([0.0, 5.0], [1e5, 1e5])
    env = moving_load_passage(br, train, 25.0, rail_weights=[0.8, 0.2], rail_spacing=1.505,
                              dtype=np.float64)
    qmax = np.max(np.abs([env.disp_max[0, 200], env.disp_min[0, 200]])) / (0.5 * a * 1e-2)
    dx = np.sin(np.pi * (env.twist_x + 3.0) / L) - np.sin(np.pi * env.twist_x / L)
    exact = qmax * a * 1e-2 * np.abs(dx) * 1.435 / 1.505
    np.testing.assert_allclose(env.twist_max, exact, rtol=1e-6, atol=1e-6 * exact.max())
    g = env.deck_maxima()["twist_max_mm_per_3m"]
    assert g.value == pytest.approx(exact.max() * 1e3, rel=1e-6)
    assert g.x == pytest.approx(0.0, abs=0.06) or g.x == pytest.approx(L - 3.0, abs=0.06)


# ------------------------------------------------------- against the interaction solver
@pytest.fixture(scope="module")
def coarse(coarse_default_run):
    """The coarse girder's default modes (tests/conftest.py), kept to 8 Hz."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ia.ModalBridge.load(coarse_default_run.modes_path).truncated(8.0)


def test_against_simulate_on_the_coarse_girder(coarse):
    """Moving forces (no vehicle, no contact) through simulate and the linear path, the coarse
    girder's 91 modes up to 8 Hz (the others' static part kept): maxima to 1e-3 of the output's
    largest |value|. Measured at dt = 0.5 ms: deflection 1.0e-5, acceleration 7.5e-6, stresses
    <= 4.9e-4 of max |sigma| (Newmark's error: 1.2e-4 at 0.25 ms, the recursion's maxima move
    by 1.5e-5)."""
    v, dt = 80.0, 5e-4
    train = ia.Train.moving_forces([0.0, 3.0, 14.0, 17.0], [1.7e5] * 4)
    res = ia.simulate(coarse, train, v, dt=dt, t_after=0.5)   # enters 20 m / v = 500 steps in
    n0 = round(res.t_enter / dt)
    env = moving_load_passage(coarse, train, v, dt=dt, t_after=0.5, dtype=np.float64)
    n = min(env.t.size, res.t.size - n0)
    for i, name in enumerate(coarse.obs_names):
        for ours, theirs in ((env.obs_disp[:n, i], res.obs[name].disp[n0:n0 + n]),
                             (env.obs_acc[:n, i], res.obs[name].acc[n0:n0 + n])):
            assert abs(np.abs(ours).max() / np.abs(theirs).max() - 1) < 1e-3
    for i, name in enumerate(coarse.stress_names):
        s = res.stress[name][n0:n0 + n]
        scale = np.abs(s).max()
        for ours, theirs in ((env.stress[:n, i].max(), s.max()), (env.stress[:n, i].min(), s.min())):
            assert abs(ours - theirs) < 1e-3 * scale, (name, ours, theirs)
    # the whole-deck envelope holds the observation point's own extremes (all modes <= 8 Hz
    # are under the content limit)
    assert env.disp_min.min() <= env.obs_disp.min() * (1 - 1e-9)
    assert env.deck_maxima()["deck_acc_max"].value >= 0.99 * np.abs(env.obs_acc).max()


def two_rail_bridge(x1):
    """Two rails with a bending and a torsional mode, rail 1 on stations ``x1``."""
    x0 = np.linspace(0.0, L, 201)
    def shapes(x):
        s1, s2 = np.sin(np.pi * x / L), np.sin(2 * np.pi * x / L)
        return np.stack([s1, 0.5 * s2], -1) * 4e-3, np.stack([s1, -0.5 * s2], -1) * 4e-3
    return ia.ModalBridge(freq_hz=[4.0, 9.0], damping_ratio=[0.01, 0.01],
                          rail_x=np.stack([x0, x1]),
                          rail_phi=np.stack([shapes(x0)[0], shapes(x1)[1]]))


def test_rails_on_different_stations_agree_with_shared_ones():
    """The line per rail and the cross-level read across the rails' stations: the same envelopes
    as on shared stations, to the spline's interpolation error."""
    train = ia.Train.moving_forces([0.0, 4.0], [1e5, 1e5])
    kw = dict(rail_weights=[0.3, 0.7], dtype=np.float64, dt=2e-3)
    a = moving_load_passage(two_rail_bridge(np.linspace(0.0, L, 201)), train, 30.0, **kw)
    u = np.linspace(0.0, 1.0, 201)
    b = moving_load_passage(two_rail_bridge(L * (u + 0.05 * np.sin(2 * np.pi * u))), train, 30.0,
                            **kw)
    for f in ("disp_min", "disp_max", "acc_max"):
        ref = getattr(a, f)[0]
        assert np.abs(getattr(b, f)[0] - ref).max() < 1e-5 * np.abs(ref).max(), f
    assert np.abs(b.twist_max - a.twist_max).max() < 1e-5 * a.twist_max.max()


def test_inputs_are_checked():
    b = beam(n_modes=2)
    with pytest.raises(ia.SimulationInputError, match="no vehicles"):
        moving_load_passage(b, ia.Train.load("paper"), 30.0)
    for kw in (dict(speed=0.0), dict(speed=30.0, dt=-1.0), dict(speed=30.0, rail_spacing=0.0),
               dict(speed=30.0, block=0), dict(speed=30.0, stride=0)):
        with pytest.raises(ia.SimulationInputError):
            moving_load_passage(b, ia.Train.moving_forces([0.0], [1e5]), **kw)


# ------------------------------------------------ the fast path against the current one
FIELDS = ("disp_min", "disp_max", "stat_min", "acc_max", "twist_max", "stress_max", "stress_min")


def _station_change(a, b):
    return {f: float(np.abs(getattr(a, f) - getattr(b, f)).max() / np.abs(getattr(b, f)).max())
            for f in FIELDS if getattr(b, f).size}


def test_defaults_against_the_linear_path_on_the_coarse_girder(coarse):
    """The defaults (cubic force at 10 steps per period of the highest mode, every step
    sampled, every mode) against the linear path (20 steps per period,
    every 2nd step sampled, every mode): HSLM-A1 at 300 km/h on the coarse girder's modes to
    8 Hz (12.6 ms and 6.3 ms steps). Tolerances twice the measured changes (per-station
    envelopes over their largest value: deflection 1.3e-3, acceleration 7.0e-3, twist
    1.6e-3, stresses 1.0e-3, crawl 1.9e-7 (float32 rounding: 2.6 x); whole-deck maxima:
    acceleration 2.8e-3, deflection 1.2e-4, twist 1.6e-3); against the cubic force at an
    eighth of the step the defaults err no more than the linear path on the deflection and
    acceleration (measured 1.9e-3 / 4.4e-3 against 2.7e-3 / 4.7e-3)."""
    train = ia.Train.load("hslm_a1")
    new = moving_load_passage(coarse, train, 300 / 3.6)
    old = moving_load_passage(coarse, train, 300 / 3.6, force="linear", mode_tol=0.0)
    assert new.meta["force"] == "cubic" and old.meta["stride"] == 2
    st = _station_change(new, old)
    d, d0 = new.deck_maxima(), old.deck_maxima()
    deck = {k: abs(d[k].value / d0[k].value - 1) for k in ("deck_acc_max", "deflection_max",
                                                            "twist_max_mm_per_3m")}
    tol = dict(disp_min=2.6e-3, disp_max=2.6e-3, stat_min=5e-7, acc_max=1.4e-2, twist_max=3.2e-3,
               stress_max=2.1e-3, stress_min=2.1e-3)
    assert all(st[f] < tol[f] for f in st), st
    dtol = dict(deck_acc_max=5.5e-3, deflection_max=2.4e-4, twist_max_mm_per_3m=3.2e-3)
    assert all(deck[k] < dtol[k] for k in deck), deck
    fine = moving_load_passage(coarse, train, 300 / 3.6, dt=new.meta["dt"] / 8, mode_tol=0.0,
                               dtype=np.float64)
    e_new, e_old = _station_change(new, fine), _station_change(old, fine)
    for f in ("disp_max", "disp_min", "acc_max"):
        assert e_new[f] <= e_old[f], (f, e_new[f], e_old[f])


def test_modes_left_out_move_the_envelopes_within_their_bound(coarse):
    """float64, the same force: leaving modes out at mode_tol = 1e-2 (large, for the 91 modes
    to 8 Hz to leave some out) moves every station's deflection, acceleration and twist
    envelope by at most the bound it states (meta["mode_bounds"] times meta["mode_scales"]:
    the triangle inequality, no tolerance)."""
    train = ia.Train.load("hslm_a1")
    kw = dict(dtype=np.float64, t_after=0.5)
    full = moving_load_passage(coarse, train, 250 / 3.6, mode_tol=0.0, **kw)
    cut = moving_load_passage(coarse, train, 250 / 3.6, mode_tol=1e-2, **kw)
    m = cut.meta
    assert m["n_modes_disp_kept"] < coarse.n_modes and m["n_modes_acc_kept"] < m["n_modes_acc"]
    assert full.meta["n_modes_disp_kept"] == coarse.n_modes
    b, sc = m["mode_bounds"], m["mode_scales"]
    assert all(0 < v <= 1e-2 for v in b.values()), b
    for f, q in (("disp_min", "disp"), ("disp_max", "disp"), ("acc_max", "acc"),
                 ("twist_max", "twist")):
        change = np.abs(getattr(cut, f) - getattr(full, f)).max()
        assert 0 < change <= b[q] * sc[q], (f, change, b[q] * sc[q])
