"""The modal cross-compliance between wheels, ``W = Phi_w diag(b) Phi_w^T``, from its table.

The table's bicubic against the sum over the modes of the spline shapes at the same
positions (the same cubics, another order of the products: equal to rounding); the passage
with the table against the passage that sweeps the modes in every iteration and against the
plain-numpy twin (the same iterates: equal to rounding, the same iteration counts).
"""

import numpy as np
import pytest

import interaction as ia
from interaction.solver import integrator, integrator_numpy
from interaction.solver.errors import SimulationInputError
from interaction.solver.integrator_steps import (cross_band, cross_compliance, cross_compliance_table,
                                          modal_flexibility)
from interaction.solver.simulate import prepare_run, use_cross_table
from interaction.solver.track_lines import eval_lines


def two_span(**kw):
    return ia.ModalBridge.continuous_beam([20.0, 20.0], EI=2e10, mass_per_m=1e4, n_modes=8,
                                          damping=0.02, **kw)


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_table_is_the_sum_over_the_modes(dtype):
    """Five wheels moving together over 300 steps of 2 cm (they change segments on the way):
    the polynomials held per pair against the sum over the modes of the spline shapes at the
    same positions (the same cubics, the products in another order: measured 1.8e-15 of the
    largest; 1e-14 leaves room for another order of the rounding)."""
    b = two_span()
    X, C, npts = b.track_lines(dtype=dtype)
    bj = modal_flexibility(b.omega, b.damping_ratio, 5e-4)
    reach = 12.0
    T = cross_compliance_table(X, C, npts, bj, reach)
    x0 = np.array([15.0, 14.2, 9.999, 7.05, 3.3])         # within 12 m of one another
    xs = X[0, : npts[0]]
    n = x0.size
    W = np.zeros((n, n))
    ps, pd, pp = np.full((n, n, 2), -1), np.zeros((n, n)), np.zeros((n, n, 7))
    worst, refreshed = 0.0, 0
    for step in range(300):
        dist = 0.02 * step
        x = x0 + dist
        seg = np.searchsorted(xs, x, side="right") - 1
        held = ps.copy()
        assert cross_compliance(T, np.arange(n), seg[:, None], (x - xs[seg])[:, None], n, dist,
                                W, ps, pd, pp)
        refreshed += int(np.any(ps != held))
        phi = eval_lines(X, C.astype(float), npts, x)
        ref = (phi * bj) @ phi.T
        worst = max(worst, np.abs(W - ref).max() / np.abs(ref).max())
    assert worst < 1e-14
    assert 10 < refreshed < 300              # held between segment changes: measured 89 rebuilds
    assert np.abs(ref - np.diag(np.diag(ref))).max() > 0.05 * np.abs(ref).max()   # not local
    # two wheels further apart than the band: reported, not read out of bounds
    far = np.array([1.0 + reach + 2 * (xs[1] - xs[0]), 1.0])
    sf = np.searchsorted(xs, far, side="right") - 1
    assert not cross_compliance(T, np.arange(2), sf[:, None], (far - xs[sf])[:, None], 2, 0.0,
                                np.zeros((2, 2)), np.full((2, 2, 2), -1), np.zeros((2, 2)),
                                np.zeros((2, 2, 7)))


def test_band_covers_the_reach():
    x = np.concatenate([[0.0], np.cumsum(np.random.default_rng(1).uniform(0.2, 1.0, 60))])
    n_band = cross_band(x[None], np.array([x.size]), 5.0)
    seg = np.arange(x.size - 1)
    # every pair of points <= 5 m apart lies within the band
    p = np.linspace(x[0], x[-1], 3001)
    sp = np.minimum(np.searchsorted(x, p, side="right") - 1, x.size - 2)
    d = sp[None, :] - sp[:, None]
    near = (np.abs(p[None, :] - p[:, None]) <= 5.0)
    assert d[near].max() < n_band
    assert n_band <= int(5.0 / 0.2) + 2 and seg.size > n_band


def passage(paper_car, sc, table, fn=integrator.run, n=1800):
    b = two_span(static_correction=True)
    cars = ia.Train.of_cars(paper_car, 2, 25.0)
    train = ia.Train(vehicles=cars.vehicles, offsets=cars.offsets, force_x=[-60.0, -63.0],
                     forces=[8e4, 8e4], name="mixed")
    irr = ia.Irregularity.german("low", length=300.0, seed=3, wavelengths=(2.0, 80.0))
    run = prepare_run(b, train, 150 / 3.6, irr, static_correction=sc, cross_table=table)
    assert (run.track.cross.shape[0] > 0) == table
    out = run.outputs.filled()                  # NaN: every compared value is the run's own
    assert fn(*run.kernel_args(grid=run.grid._replace(n_steps=n), outputs=out))[0] == 0
    return [x[: n + 1] for x in (out.P, out.obs_d, out.obs_a, out.iterations)]


@pytest.mark.parametrize("sc", ["outputs", "coupled"])
def test_table_sweeps_and_twin_agree(paper_car, sc):
    """Two cars and two moving forces over a corrected two-span beam with irregularity (the
    cars enter, cross and leave within the 1800 steps): the table, the sweeps over the modes
    and the numpy twin give the same forces, displacements and accelerations (measured, of
    the largest: 9.3e-11, 8.3e-12, 4.4e-11; tolerances 2e-10, 2e-11, 1e-10) in the same
    iterations."""
    tab = passage(paper_car, sc, True)
    for other in (passage(paper_car, sc, False),
                  passage(paper_car, sc, True, fn=integrator_numpy.run_numpy)):
        for x, y, tol in zip(tab[:3], other[:3], (2e-10, 2e-11, 1e-10)):
            np.testing.assert_allclose(y, x, rtol=0, atol=tol * np.abs(x).max())
        np.testing.assert_array_equal(other[3], tab[3])
    assert tab[0][:, :8].max() > 1.05 * tab[0][0, :8].max()     # dynamic contact: measured 1.08


def test_kernel_reports_a_table_shorter_than_the_train(paper_car):
    b = two_span()
    train = ia.Train.of_cars(paper_car, 2, 25.0)
    run = prepare_run(b, train, 30.0, cross_table=True)
    short = np.ascontiguousarray(run.track.cross[:, :1])           # the segment itself only
    status, step = integrator.run(*run.kernel_args(track=run.track._replace(cross=short)))
    assert status == 2 and 0 < step < run.n_steps


def test_cross_table_option_and_choice(paper_car):
    train = ia.Train.of_cars(paper_car, 1, 25.0)
    with pytest.raises(SimulationInputError,
                       match="cross_table: expected None, True or False, got 'yes'"):
        prepare_run(two_span(), train, 30.0, cross_table="yes")
    one = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    n = one.rail_x.shape[1]
    xb = np.sort(np.concatenate([[0.0, 25.0], np.random.default_rng(0).uniform(0.1, 24.9, n - 2)]))
    pb = one.shapes_at(xb)
    diff = ia.ModalBridge(one.freq_hz, one.damping_ratio, np.stack([one.rail_x[0], xb]),
                          np.stack([one.rail_phi[0], pb]), one.obs_names, one.obs_phi)
    with pytest.raises(SimulationInputError, match="cross_table: the table needs one track line, "
                                                   "the rails give 2"):
        prepare_run(diff, train, 30.0, cross_table=True)
    assert prepare_run(diff, train, 30.0).track.cross.shape[0] == 0     # two lines: the sweeps
    # the choice: the table where it costs less than the sweeps it saves
    assert use_cross_table(426, 152, 54584, 40, 1) and not use_cross_table(426, 152, 54584, 40, 2)
    assert not use_cross_table(426, 152, 500, 40, 1) and not use_cross_table(426, 152, 54584, 0, 1)
    assert not use_cross_table(20000, 300, 10**7, 40, 1)             # > 512 MB
    for n_el in (20, 1000):           # 1 m stations: the table; 2 cm: the sweeps
        b = ia.ModalBridge.continuous_beam([20.0, 20.0], EI=2e10, mass_per_m=1e4, n_modes=8,
                                           elements_per_span=n_el)
        run = prepare_run(b, train, 30.0)
        assert (run.track.cross.shape[0] > 0) == (n_el == 20)


def test_newton_step_holds_the_bogie_axle_pairs(paper_car):
    """The Newton Jacobian holds, besides each wheel's point compliance, the modal compliance
    between a vehicle's consecutive wheels (a bogie's two axles, 2.5 m apart, the most strongly
    coupled pair). Three cars over the two-span beam at 300 km/h: measured 2.0016 iterations a
    step (no step above 3), against 2.216 with the point compliances alone; the bound 2.05
    leaves room for ~190 of the 3,854 steps' counts to differ on another CPU's rounding and
    fails if the pairs are left out."""
    train = ia.Train.of_cars(paper_car, 3, 25.0)
    irr = ia.Irregularity.german("low", length=400.0, seed=3, wavelengths=(2.0, 80.0))
    res = ia.simulate(two_span(), train, speed=300 / 3.6, irregularity=irr)
    assert res.iterations.size > 3800
    assert res.mean_iterations < 2.05 and res.iterations.max() <= 3
