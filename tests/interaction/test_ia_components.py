"""Modal bridge, vehicles, trains, irregularity, contact and results, component by component."""

import numpy as np
import pytest
import scipy.signal

import interaction as ia
from interaction.solver.irregularity import fra_psd, german_psd


# ------------------------------------------------------------------- modal bridge
def test_simply_supported_closed_form():
    b = ia.ModalBridge.simply_supported(L=25.0, EI=2.87e9 * 2.9, mass_per_m=2303.0, n_modes=4)
    n = np.arange(1, 5)
    np.testing.assert_allclose(b.freq_hz, (n * np.pi / 25.0) ** 2 * np.sqrt(2.87e9 * 2.9 / 2303.0) / (2 * np.pi))
    assert b.freq_hz[0] == pytest.approx(4.778, rel=1e-3)       # Yang & Yau (1997): f1 = 4.778 Hz
    # mass normalisation: integral m phi^2 dx = 1
    x = b.rail_x[0]
    np.testing.assert_allclose(np.trapezoid(2303.0 * b.rail_phi[0] ** 2, x, axis=0), 1.0, rtol=1e-4)


def test_cubic_interpolation_between_stations():
    b = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=10)
    x = np.linspace(-1.0, 26.0, 2001)
    k = np.arange(1, 11) * np.pi / 25.0
    exact = np.sqrt(2 / (2303.0 * 25.0)) * np.sin(np.outer(x, k)) * ((x >= 0) & (x <= 25))[:, None]
    err = np.abs(b.shapes_at(x) - exact).max() / np.abs(exact).max()
    assert err < 1e-5                     # cubic spline, 161 stations for mode 10
    assert np.all(b.shapes_at([-0.5, 25.5]) == 0.0)   # off the bridge: rigid ground


def test_continuous_beam_two_spans_closed_form():
    """Two equal spans: f1 = simply supported span; f2 = clamped-pinned span, (3.9266/pi)^2 f1."""
    EI, m, Ls = 1.0e10, 1.0e4, 30.0
    b = ia.ModalBridge.continuous_beam([Ls, Ls], EI=EI, mass_per_m=m, n_modes=4)
    f_ss = (np.pi / Ls) ** 2 * np.sqrt(EI / m) / (2 * np.pi)
    assert b.freq_hz[0] == pytest.approx(f_ss, rel=1e-6)
    assert b.freq_hz[1] == pytest.approx((3.92660231 / np.pi) ** 2 * f_ss, rel=1e-6)
    assert b.obs_names == ["midspan_1", "midspan_2"]
    # antisymmetric first mode: equal and opposite mid-span values
    assert b.obs_phi[0, 0] == pytest.approx(-b.obs_phi[1, 0], rel=1e-7)
    x = b.rail_x[0]
    np.testing.assert_allclose(np.trapezoid(m * b.rail_phi[0] ** 2, x, axis=0), 1.0, rtol=1e-3)


def test_modal_bridge_round_trip(tmp_path):
    b = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3,
                                        damping=0.02, section_modulus=1.2)
    p = tmp_path / "modes.npz"
    b.save(p)
    c = ia.ModalBridge.load(p)
    for k in ("freq_hz", "damping_ratio", "rail_x", "rail_phi", "obs_phi", "stress_phi"):
        np.testing.assert_array_equal(getattr(c, k), getattr(b, k))
    assert c.obs_names == ["midspan"] and c.stress_names == ["midspan"]
    assert c.meta["kind"] == "simply_supported"
    assert not list(tmp_path.glob("*.npz.*")) and len(list(tmp_path.iterdir())) == 1


def test_two_rails_default_half_force_each():
    """Two identical rails + equal shares give the same response as one rail."""
    one = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    two = ia.ModalBridge(one.freq_hz, one.damping_ratio, np.repeat(one.rail_x, 2, 0),
                         np.concatenate([one.rail_phi * 1.5, one.rail_phi * 0.5]),
                         one.obs_names, one.obs_phi)
    tr = ia.Train.moving_forces([0.0], 1e5)
    r1, r2 = ia.simulate(one, tr, 20.0), ia.simulate(two, tr, 20.0)
    np.testing.assert_allclose(r2.obs["midspan"].disp, r1.obs["midspan"].disp, rtol=1e-12, atol=1e-15)
    r3 = ia.simulate(two, tr, 20.0, rail_weights=[1.0, 0.0])    # all on rail 1 (1.5x shapes)
    assert r3.obs["midspan"].disp.min() == pytest.approx(1.5 * r1.obs["midspan"].disp.min(), rel=1e-6)


# ------------------------------------------------------------------------ vehicles
def test_ten_dof_static_loads_and_modes(paper_car):
    u0, P0 = paper_car.static_state()
    W = (41750 + 2 * 3040 + 4 * 1780) * ia.GRAVITY
    np.testing.assert_allclose(P0, W / 4, rtol=1e-10)
    # springs: secondary carries body/2 per bogie, primary (body/2 + bogie)/2 per wheelset
    ks, kp = 5.3e5, 1.18e6
    delta_s = 41750 * ia.GRAVITY / 2 / ks
    delta_p = (41750 / 2 + 3040) * ia.GRAVITY / 2 / kp
    assert u0[2] - u0[0] == pytest.approx(delta_s, rel=1e-9)
    assert u0[6] - u0[2] == pytest.approx(delta_p, rel=1e-9)
    # Hertz compression of each of the two wheels at P0/2 (Zhai: ~88 um at 70 kN)
    G = ia.hertz_coefficient(0.43)
    assert -u0[6] == pytest.approx(G * (P0[0] / 2) ** (2 / 3), rel=1e-9)
    # wheels held: the lowest mode is car-body bounce on the suspension chain (bogies light)
    keep = np.arange(6)
    Kc, Mc = paper_car.K[np.ix_(keep, keep)], paper_car.M[np.ix_(keep, keep)]
    lam = np.linalg.eigvals(np.linalg.solve(Mc, Kc))
    f = np.sort(np.sqrt(np.abs(lam.real))) / (2 * np.pi)
    k_body = 2 * (ks * 2 * kp / (ks + 2 * kp))
    assert f[0] == pytest.approx(np.sqrt(k_body / 41750) / (2 * np.pi), rel=0.05)


def test_hertz_oracle():
    G = ia.hertz_coefficient(0.43)
    assert G == pytest.approx(5.18e-8, rel=2e-3)
    from interaction.solver.contact import hertz_force, hertz_tangent
    delta0 = G * 70e3 ** (2 / 3)
    assert delta0 == pytest.approx(88e-6, rel=0.01)
    assert hertz_tangent(delta0, G, 1) == pytest.approx(1.2e9, rel=0.02)
    assert hertz_force(delta0, G, 1) == pytest.approx(70e3, rel=1e-12)
    assert hertz_force(-1e-6, G, 1) == 0.0 and hertz_force(0.0, G, 2) == 0.0


def test_vehicle_from_matrices_weight():
    M = np.diag([1000.0, 500.0, 100.0])
    K = np.array([[2e5, 0, -2e5], [0, 1e5, 0], [-2e5, 0, 2e5]])
    K[1, 1] = 1e5
    v = ia.Vehicle.from_matrices(M, np.zeros((3, 3)), K, wheel_dofs=[2], rotation_dofs=[1])
    np.testing.assert_allclose(v.gravity_force(), [-1000 * ia.GRAVITY, 0.0, -100 * ia.GRAVITY])
    _, P0 = v.static_state()
    assert P0[0] == pytest.approx(1100 * ia.GRAVITY, rel=1e-10)


# -------------------------------------------------------------------------- trains
def test_paper_train():
    t = ia.Train.load("paper")
    assert len(t.vehicles) == 10 and t.n_wheels == 40
    assert t.length == pytest.approx(9 * 25.0 + 20.0)
    np.testing.assert_allclose(t.wheel_positions()[:8], [0, -2.5, -17.5, -20, -25, -27.5, -42.5, -45])


@pytest.mark.parametrize("i, n_coaches, d, P", [(1, 18, 2.0, 170e3), (2, 17, 3.5, 200e3), (10, 11, 2.0, 210e3)])
def test_hslm_a(i, n_coaches, d, P):
    t = ia.Train.load(f"hslm_a{i}")
    x = -t.force_x
    D = 17.0 + i
    assert t.n_wheels == 8 + 2 * (n_coaches + 3)
    np.testing.assert_allclose(x[:4], [0, 3, 14, 17])
    assert x[4] - x[3] == pytest.approx(3.525)
    assert x[5] - x[4] == pytest.approx(d)
    # EN 1991-2 Annex E, Figure E.1: the end coach is D long between couplings, so its inner
    # bogie is D - (d + 3.525)/2 behind the outer one; the articulated bogies after it are D apart
    assert x[6] - x[4] == pytest.approx(D - (d + 3.525) / 2)
    assert x[8] - x[6] == pytest.approx(D)
    np.testing.assert_allclose(t.forces, P)
    np.testing.assert_allclose(x[-1] - x[::-1], x)         # symmetric train


# -------------------------------------------------------------------- irregularity
@pytest.mark.parametrize("make, psd", [
    (lambda s: ia.Irregularity.german("low", length=2000.0, seed=s), lambda w: german_psd(w, "low")),
    (lambda s: ia.Irregularity.german("high", length=2000.0, seed=s), lambda w: german_psd(w, "high")),
    (lambda s: ia.Irregularity.fra(cls=5, length=2000.0, seed=s), lambda w: fra_psd(w, 5)),
])
def test_sample_psd_matches_target(make, psd):
    """Welch PSD over 6 seeds against S(Omega) in every octave of 1-40 m wavelength, and one
    sample's variance against the integral of S over 0.5-80 m.

    The samples are seeded, so their spread about the target is deterministic: a fixed number
    for these seeds, not a random draw at each run. Measured: octave means within 2.69 %
    (largest at 32 m, where the octave holds fewest Welch bins; 2.61 % for both German
    spectra, which share the phases), held at 5.5 %; the variance of seed 0 within 2.34 %
    (FRA 5) and 2.24 % (German), held at 5 %. A change of the generator's random stream moves
    these within the statistical spread (about 1/sqrt(bins x segments x seeds) per octave,
    a few %), so the bound is tied to these seeds."""
    ps = []
    for seed in range(6):
        irr = make(seed)
        dx = irr.x[1] - irr.x[0]
        f, p = scipy.signal.welch(irr.z, fs=1.0 / dx, nperseg=8192)
        ps.append(p)
    W = 2 * np.pi * f
    S = np.mean(ps, axis=0) / (2 * np.pi)         # one-sided, per cycle/m -> per rad/m
    for lam in (1.0, 2.0, 4.0, 8.0, 16.0, 32.0):
        band = (W >= 2 * np.pi / (lam * 1.41)) & (W <= 2 * np.pi / (lam / 1.41))
        ratio = S[band].mean() / psd(W[band]).mean()
        assert ratio == pytest.approx(1.0, abs=0.055), lam
    # variance equals the integral of S over the band
    w = np.linspace(2 * np.pi / 80, 2 * np.pi / 0.5, 200001)
    assert np.var(make(0).z) == pytest.approx(np.trapezoid(psd(w), w), rel=0.05)


def test_irregularity_seeded_and_periodic():
    a = ia.Irregularity.german("low", length=600.0, seed=7)
    b = ia.Irregularity.german("low", length=600.0, seed=7)
    c = ia.Irregularity.german("low", length=600.0, seed=8)
    x = np.linspace(0, 600, 777)
    np.testing.assert_array_equal(a.elevation(x), b.elevation(x))
    assert not np.allclose(a.elevation(x), c.elevation(x))
    np.testing.assert_allclose(a.elevation(x + 600.0), a.elevation(x), atol=1e-15)
    # the wavelength band is honoured: nothing longer than 80 m or shorter than 0.5 m
    spec = np.abs(np.fft.rfft(a.z))
    k = np.arange(spec.size)
    lam = 600.0 / np.maximum(k, 1)
    assert spec[(lam > 80.0) | (lam < 0.5)].max() < 1e-12 * spec.max()



def test_irregularity_under_wheels_is_the_elevation_of_their_positions():
    """The walk along the grid against np.interp of every position (``elevation``): the same
    interpolation, so equal to rounding of the positions (1e-13 m of a 3 km run); a periodic
    profile read over five periods, and a measured one read past both its ends (clamped)."""
    irr = ia.Irregularity.german("low", length=600.0, seed=7)
    x_front = np.linspace(-700.0, 2400.0, 40001)
    off = -np.array([0.0, 2.5, 17.5, 20.0, 26.3, 600.0, 1234.5])
    z = irr.under_wheels(x_front, off)
    np.testing.assert_allclose(z, irr.elevation(x_front[:, None] + off[None, :]), rtol=0,
                               atol=1e-13)
    meas = ia.Irregularity.from_profile(np.linspace(-10.0, 10.0, 201),
                                        np.sin(np.linspace(-10.0, 10.0, 201)))
    xs = np.linspace(-12.0, 12.0, 997)
    z = meas.under_wheels(xs, np.array([0.0, -0.35]))
    np.testing.assert_allclose(z[:, 1], np.interp(xs - 0.35, meas.x, meas.z), rtol=0, atol=1e-15)
    assert z[0, 0] == meas.z[0] and z[-1, 0] == meas.z[-1]


# ------------------------------------------------------------------------ results
def test_result_save_load_and_maxima(tmp_path, paper_car):
    beam = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3,
                                           section_modulus=1.0)
    irr = ia.Irregularity.german("low", length=200.0, seed=1)
    res = ia.simulate(beam, paper_car, 100 / 3.6, irr, store_modal=True)
    p = tmp_path / "run.npz"
    res.save(p)
    back = ia.Result.load(p)
    np.testing.assert_array_equal(back.obs["midspan"].acc, res.obs["midspan"].acc)
    np.testing.assert_array_equal(back.contact_force, res.contact_force)
    np.testing.assert_array_equal(back.q, res.q)
    assert back.meta["speed"] == pytest.approx(100 / 3.6)
    m = res.maxima()
    sel = res.t >= res.t_enter
    assert m["obs.midspan.disp_max"] == np.abs(res.obs["midspan"].disp[sel]).max()
    assert m["unloading_max"] == res.unloading[sel].max()
    assert m["stress.midspan.max"] > 0
    np.testing.assert_allclose(res.unloading, (res.static_force - res.contact_force) / res.static_force)
    # obs/stress are the documented linear maps of q
    np.testing.assert_allclose(res.obs["midspan"].disp, res.q @ beam.obs_phi[0], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(res.stress["midspan"], res.q @ beam.stress_phi[0], rtol=1e-12, atol=1e-6)
    csv = tmp_path / "max.csv"
    res.save_maxima_csv(csv)
    rows = dict(line.split(",") for line in csv.read_text().splitlines()[1:])
    assert float(rows["unloading_max"]) == m["unloading_max"]
    assert float(rows["speed_m_per_s"]) == pytest.approx(100 / 3.6)


# ------------------------------------------------------------------ time stepping
def test_default_dt_and_run_length(paper_car):
    beam = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=2)
    tr = ia.Train.moving_forces([0.0, 10.0], 1e5)
    # moving forces: 20 steps per period of the highest mode
    assert ia.choose_dt(beam, tr, 30.0) == pytest.approx(1 / (20 * beam.freq_hz[-1]))
    # a vehicle: 10 steps per period of the wheelset on its linearised Hertz spring
    G = ia.hertz_coefficient(0.43)
    _, P0 = paper_car.static_state()
    k = 2 * 1.5 * (P0[0] / 2) ** (1 / 3) / G
    fc = np.sqrt(k / 1780.0) / (2 * np.pi)
    train = ia.Train(vehicles=[paper_car], offsets=[0.0])
    assert ia.choose_dt(beam, train, 30.0) == pytest.approx(1 / (10 * fc), rel=1e-9)
    # irregularity: 10 steps per passage of the shortest wavelength
    irr = ia.Irregularity.german("low", length=200.0, seed=0, wavelengths=(0.5, 50.0))
    assert ia.choose_dt(beam, train, 120.0, irr) == pytest.approx(0.5 / (10 * 120.0))
    # the run: train on the approach (run_in = length + 20 m), ends 2/f1 after the last wheel leaves
    res = ia.simulate(beam, tr, speed=30.0)
    assert res.x_front[0] == pytest.approx(-20.0)
    assert res.t_enter == pytest.approx(20.0 / 30.0)
    t_last_off = (25.0 + 10.0 + 20.0) / 30.0
    assert res.t[-1] == pytest.approx(t_last_off + 2 / beam.freq_hz[0], abs=res.meta["dt"])


def test_irregularity_faded_in_no_start_transient(paper_car):
    beam = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    irr = ia.Irregularity.german("high", length=300.0, seed=4)
    res = ia.simulate(beam, paper_car, speed=40.0, irregularity=irr)
    # t = 0 is the static state; the cosine fade-in (0 -> 1 over the 20 m ahead of the train)
    # lets the profile grow smoothly: small deviations at first, no start-up jolt
    np.testing.assert_allclose(res.contact_force[0], res.static_force, rtol=1e-12)
    first = res.t < 0.05
    assert np.abs(res.unloading[first]).max() < 0.01
    # later the profile acts
    assert res.unloading.max() > 0.01


def test_rails_with_different_stations():
    """Two rails sampled at different stations are not merged: each spline is evaluated on
    its own and weighted; same physics as one rail, to spline accuracy."""
    one = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3, n_pts=301)
    k = np.arange(1, 4) * np.pi / 25.0
    xa = np.linspace(0.0, 25.0, 301)
    xb = np.sort(np.concatenate([[0.0, 25.0], np.random.default_rng(0).uniform(0.05, 24.95, 299)]))
    pa = np.sqrt(2 / (2303.0 * 25.0)) * np.sin(np.outer(xa, k))
    pb = np.sqrt(2 / (2303.0 * 25.0)) * np.sin(np.outer(xb, k))
    pa[[0, -1]] = pb[[0, -1]] = 0.0
    diff = ia.ModalBridge(one.freq_hz, one.damping_ratio, np.stack([xa, xb]), np.stack([pa, pb]),
                          one.obs_names, one.obs_phi)
    assert diff.track_lines()[0].shape[0] == 2
    same = ia.ModalBridge(one.freq_hz, one.damping_ratio, np.stack([xa, xa]), np.stack([pa, pa]),
                          one.obs_names, one.obs_phi)
    assert same.track_lines()[0].shape[0] == 1
    tr = ia.Train.moving_forces([0.0], 1e5)
    r1, r2 = ia.simulate(one, tr, 20.0), ia.simulate(diff, tr, 20.0)
    np.testing.assert_allclose(r2.obs["midspan"].disp, r1.obs["midspan"].disp, rtol=0,
                               atol=1e-4 * np.abs(r1.obs["midspan"].disp).max())


def test_mixed_train_vehicle_and_moving_force(paper_car):
    beam = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    train = ia.Train(vehicles=[paper_car], offsets=[0.0], force_x=[-30.0], forces=[2e5])
    res = ia.simulate(beam, train, 30.0)
    assert res.contact_force.shape[1] == 5
    np.testing.assert_array_equal(res.contact_force[:, 4], 2e5)
    np.testing.assert_array_equal(res.unloading[:, 4], 0.0)
    assert list(res.wheel_vehicle) == [0, 0, 0, 0, -1]
    # the force alone gives the same bridge response as a moving-force train once the car is off
    alone = ia.simulate(beam, ia.Train.moving_forces([0.0], 2e5), 30.0, run_in=50.0)
    assert res.obs["midspan"].disp.min() < alone.obs["midspan"].disp.min()


def test_reads_the_cms_writer(tmp_path):
    from cms import contract
    beam = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    p = tmp_path / "modes.npz"
    contract.write_modes(p, beam.freq_hz, beam.rail_x, beam.rail_phi, obs_names=beam.obs_names,
                         obs_phi=beam.obs_phi, damping_ratio=0.005, meta={"note": "test"})
    back = ia.ModalBridge.load(p)
    np.testing.assert_array_equal(back.rail_phi, beam.rail_phi)
    assert back.obs_names == ["midspan"] and back.meta["note"] == "test"
    np.testing.assert_allclose(back.damping_ratio, 0.005)


def test_track_lines_cached_and_not_pickled():
    import pickle
    b = ia.ModalBridge.simply_supported(L=25.0, EI=8.3e9, mass_per_m=2303.0, n_modes=3)
    first = b.track_lines()
    assert b.track_lines() is first                        # reused across runs of a sweep
    assert b.track_lines(dtype=np.float32)[1].dtype == np.float32
    assert b.track_lines() is first                        # one cache entry per dtype
    c = pickle.loads(pickle.dumps(b))
    assert "_lines_cache" not in c.__dict__
    np.testing.assert_array_equal(c.track_lines()[1], first[1])
    b.rail_phi = b.rail_phi * 2.0                          # a replaced array invalidates it
    np.testing.assert_allclose(b.track_lines()[1], 2.0 * first[1])
