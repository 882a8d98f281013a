"""train-bridge assess end to end on small analytic bridges: files, limits, resonances, LM71,
validity, config errors, resume."""

import csv
import json

import numpy as np
import pytest

from interaction.solver import beams
from interaction.solver.modal_bridge import ModalBridge
from interaction.study import cli
from interaction.study.assess import run_assessment
from interaction.study.assess_lm71 import lm71_rail_deflection
from interaction.study.assess_config import (
    AssessConfig,
    AssessConfigError,
    load_assess_config,
)
from interaction.study.assess_report import MAXIMA_COLUMNS

L, F1, MU = 20.0, 3.0, 1.0e4


def two_rail_beam(L=L, f1=F1, m=MU, n_modes=5, zeta=0.01, tors=0.05):
    """A simply supported beam on two rails (rigid cross-section, the static correction on
    both) plus one torsional mode at 1.7 f1 (rails in antiphase): the twist is not zero."""
    ei = (2 * np.pi * f1 / (np.pi / L)) ** 2 / (np.pi / L) ** 2 * m
    d = beams.simply_supported(L, ei, m, n_modes, zeta, None, 0.5, True)
    x = d["rail_x"][0]
    s = np.sqrt(2 / (m * L)) * np.sin(np.pi * x / L) * tors
    phi = np.concatenate([np.stack([d["rail_phi"][0]] * 2), np.stack([s, -s])[..., None]], 2)
    freq = np.append(d["freq_hz"], 1.7 * f1)
    o = np.argsort(freq)
    G = d["rail_flex_res"][0, :, 0, :]
    return ModalBridge(
        freq_hz=freq[o], damping_ratio=np.full(freq.size, zeta), rail_x=np.stack([x, x]),
        rail_phi=phi[:, :, o], obs_names=["midspan"],
        obs_phi=np.append(d["obs_phi"], [[0.0]], 1)[:, o], stress_names=["midspan"],
        stress_phi=np.append(d["stress_phi"], [[0.0]], 1)[:, o],
        rail_flex_res=np.broadcast_to(G[None, :, None, :], (2,) + G.shape[:1] + (2,) + G.shape[1:]).copy(),
        obs_flex_res=np.stack([d["obs_flex_res"][:, 0]] * 2, axis=1),
        stress_flex_res=np.stack([d["stress_flex_res"][:, 0]] * 2, axis=1),
        meta={**d["meta"], "spans": [L]})


ARGS = ["--trains", "hslm_a1,hslm_a2", "--line-speed-kmh", "180", "--speed-step-kmh", "10",
        "--workers", "1"]


@pytest.fixture(scope="module")
def assessed(tmp_path_factory):
    d = tmp_path_factory.mktemp("assess")
    modes = d / "modes.npz"
    two_rail_beam().save(modes)
    out = d / "out"
    assert cli.main(["-q", "assess", "--modes", str(modes), *ARGS, "-o", str(out)]) == 0
    return modes, out


def test_files_limits_and_resonances(assessed):
    """The files parse; each check's limit is its clause's value; the deck-acceleration peaks of
    HSLM-A1 (D = 18 m) and A2 (19 m) lie within 1 km/h of n0 D (194.4, 205.2 km/h), mode 1, i = 1.
    Measured: 195.28 and 204.83 km/h (damped peaks: 0.88 and 0.37 km/h off the rule)."""
    _, out = assessed
    for f in ("assessment.json", "maxima.csv", "envelopes.npz", "report.md", "report.html"):
        assert (out / f).stat().st_size > 0, f
    doc = json.loads((out / "assessment.json").read_text())
    c = {k["name"]: k for k in doc["checks"]}
    assert list(c) == ["deck_acceleration", "deck_twist", "dynamic_factor", "deflection_lm71",
                       "car_body_acceleration", "unloading", "stress_impact_factor"]
    assert c["deck_acceleration"]["limit"] == 3.5 and c["deck_acceleration"]["clause"].startswith(
        "EN 1990 A2.4.4.2.1")
    tw = c["deck_twist"]
    assert tw["limit"] == (1.5 if tw["speed_kmh"] > 200 else 3.0 if tw["speed_kmh"] > 120 else 4.5)
    assert c["deflection_lm71"]["limit"] == pytest.approx(L / 600)
    assert c["dynamic_factor"]["limit"] == 1.0 and c["stress_impact_factor"]["limit"] == 0.3
    assert c["car_body_acceleration"]["value"] is None       # no car train: said, not a number
    for k in c.values():
        assert set(k) >= {"name", "limit", "value", "passed", "train", "speed_kmh", "rail", "x_m",
                          "valid", "clause"}
    # the beam resonates hard under both: the deck check fails where the rule says
    assert c["deck_acceleration"]["passed"] is False
    assert c["deck_acceleration"]["train"] in ("hslm_a1", "hslm_a2")
    for train, D in (("hslm_a1", 18.0), ("hslm_a2", 19.0)):
        pk = [p for p in doc["resonances"][train] if p["output"] == "deck_acc"]
        top = max(pk, key=lambda p: p["value"])
        assert abs(top["speed_kmh"] - F1 * D * 3.6) <= 1.0, (train, top)
        assert top["h_kmh"] <= 1.0 and top["mode"] == 1 and top["i"] == 1
        assert top["rule_speed_kmh"] == pytest.approx(F1 * D * 3.6)
    rows = list(csv.reader((out / "maxima.csv").open()))
    assert tuple(rows[0]) == MAXIMA_COLUMNS
    assert {r[0] for r in rows[1:]} == {"hslm_a1", "hslm_a2"}
    assert all(r[-1] == "true" for r in rows[1:])
    with np.load(out / "envelopes.npz") as z:
        assert z["hslm_a1/acc_max"].shape[1:] == (2, 201)
    assert "data:image/png;base64," in (out / "report.html").read_text()


def test_resume_recomputes_nothing_and_stress_limit_marks_invalid(assessed):
    """The same command again writes no passage (file names and mtimes unchanged); a stress
    limit below the stresses marks every result invalid, still recomputing nothing."""
    modes, out = assessed
    store = out / "store"
    before = {p.name: p.stat().st_mtime_ns for p in store.iterdir()}
    assert cli.main(["-q", "assess", "--modes", str(modes), *ARGS, "-o", str(out)]) == 0
    assert {p.name: p.stat().st_mtime_ns for p in store.iterdir()} == before
    doc = json.loads((out / "assessment.json").read_text())
    assert doc["provenance"]["computed"] == 0
    assert cli.main(["-q", "assess", "--modes", str(modes), *ARGS, "--stress-limit-pa", "1.0",
                     "-o", str(out)]) == 0
    assert {p.name: p.stat().st_mtime_ns for p in store.iterdir()} == before
    doc = json.loads((out / "assessment.json").read_text())
    assert all(not c["valid"] for c in doc["checks"] if c["value"] is not None
               and c["name"] != "deflection_lm71")
    rows = list(csv.reader((out / "maxima.csv").open()))
    assert all(r[-1] == "false" for r in rows[1:])
    assert "INVALID" in (out / "report.md").read_text()


def test_lm71_deflection_of_a_simply_supported_beam():
    """LM71 on the mid-span deflection's influence line of a 20 m beam (modes + static
    correction) against the closed form (point loads P b x (L² - b² - x²) / 6 L EI, the
    80 kN/m integrated), the placement searched on a 1 mm grid: 5e-5 (the influence line sampled every 0.1 m: its
    piecewise-linear reading errs by 2.2e-5, 5.5e-4 at 0.5 m)."""
    ei = 1e10
    b = ModalBridge.simply_supported(L=L, EI=ei, mass_per_m=MU, n_modes=3, static_correction=True)
    ours = lm71_rail_deflection(b)[0, 100]

    def infl(a, x=L / 2):                     # deflection at x under a unit load at a
        a = np.asarray(a, dtype=float)
        lo, hi = np.minimum(a, x), np.maximum(a, x)
        bb = L - hi
        y = bb * lo * (L**2 - bb**2 - lo**2) / (6 * L * ei)
        return np.where((a >= 0) & (a <= L), y, 0.0)
    xs = np.linspace(0.0, L, 40001)
    w = np.full(xs.size, xs[1] - xs[0])
    w[[0, -1]] /= 2
    yq = infl(xs)
    best = 0.0
    for s in np.arange(-7.0, L + 1.0, 1e-3):
        axles = 250e3 * infl(s + np.array([0.8, 2.4, 4.0, 5.6])).sum()
        udl = 80e3 * np.sum(w * yq * ((xs < s) | (xs > s + 6.4)))
        best = max(best, axles + udl)
    assert ours == pytest.approx(best, rel=5e-5)
    # Phi x alpha x LM71 against L/600 is what deflection_lm71 compares (alpha passes through)
    assert lm71_rail_deflection(b, alpha=1.21)[0, 100] == pytest.approx(1.21 * ours, rel=1e-9)


def test_two_worker_processes_kept_across_the_rounds_give_the_same_assessment(assessed,
                                                                                  tmp_path):
    """The fixture's assessment on one process and on two worker processes (one pool for the
    grid and every refinement round), each into a folder of its own: the same passages
    (speeds), checks and resonances. The twist is compared at its noise floor only: the
    fixture's loads are shared equally by the rails, so its torsional mode is not excited and
    the computed twist is the float32 rounding of the two rails' deflections (~2e-5 mm per
    3 m, against 20 mm of deflection), whose last bits and so its largest place may differ
    between processes (seen once in a full-suite run: 1.45e-5 against 1.42e-5)."""
    modes, _ = assessed
    out1, out2 = tmp_path / "one", tmp_path / "two"
    args = [a if a != "1" else "2" for a in ARGS]
    assert args[-2:] == ["--workers", "2"]
    assert cli.main(["-q", "assess", "--modes", str(modes), *ARGS, "-o", str(out1)]) == 0
    assert cli.main(["-q", "assess", "--modes", str(modes), *args, "-o", str(out2)]) == 0
    d1, d2 = (json.loads((o / "assessment.json").read_text()) for o in (out1, out2))
    assert d1["provenance"]["passages"] == d2["provenance"]["passages"] > 2 * 5
    noise = 1e-4                    # mm per 3 m: 5 x the largest rounding twist seen here
    for a, b in zip(d1["checks"], d2["checks"]):
        if a["name"] == "deck_twist":
            assert a["value"] < noise and b["value"] < noise and a["passed"] and b["passed"]
            continue
        assert (a["name"], a["train"], a["speed_kmh"], a["passed"]) == (b["name"], b["train"],
                                                                      b["speed_kmh"], b["passed"])
        if a["value"] is not None:
            assert b["value"] == pytest.approx(a["value"], rel=1e-12)
    for t in d1["resonances"]:
        assert [p["speed_kmh"] for p in d1["resonances"][t]] == [
            p["speed_kmh"] for p in d2["resonances"][t]]
    r1, r2 = (list(csv.reader((o / "maxima.csv").open())) for o in (out1, out2))
    assert [r[:2] for r in r1] == [r[:2] for r in r2]
    m1, m2 = (np.array([r[2:6] for r in rr[1:]], float) for rr in (r1, r2))
    tw = MAXIMA_COLUMNS.index("twist_max_mm_per_3m") - 2
    assert MAXIMA_COLUMNS[2:6][tw] == "twist_max_mm_per_3m"
    assert m1[:, tw].max() < noise and m2[:, tw].max() < noise
    others = [k for k in range(4) if k != tw]
    np.testing.assert_allclose(m1[:, others], m2[:, others], rtol=1e-12)


def test_lift_off_marks_the_result_invalid(tmp_path):
    """The paper's train at 144 km/h on a 25 m beam of 3 t/m at 1.6 Hz (resonance 25 m x 1.6 Hz
    = 144 km/h) through simulate: the wheels lift off (smallest contact force 0), and every
    check, row and resonance of that passage says valid = false."""
    m, f1, span = 3000.0, 1.6, 25.0
    ei = (2 * np.pi * f1) ** 2 / (np.pi / span) ** 4 * m
    b = ModalBridge.simply_supported(L=span, EI=ei, mass_per_m=m, n_modes=3, damping=0.01,
                                     section_modulus=0.5, static_correction=True)
    cfg = AssessConfig(trains=["paper"], line_speed_kmh=120.0, irregularity="none",
                       rail_pads=False, min_participation=0.0, workers=1)
    doc = run_assessment(b, cfg, tmp_path, quiet=True)
    c = {k["name"]: k for k in doc["checks"]}
    for name in ("deck_acceleration", "car_body_acceleration", "unloading",
                 "stress_impact_factor"):
        assert c[name]["valid"] is False and c[name]["invalid_results"] == 1, name
        assert c[name]["speed_kmh"] == pytest.approx(144.0)
    assert c["unloading"]["value"] == pytest.approx(1.0) and c["unloading"]["passed"] is False
    rows = list(csv.reader((tmp_path / "maxima.csv").open()))
    assert [r[-1] for r in rows[1:]] == ["false"]
    # the mode behind each peak, by the car train's Duhamel passages (through the thread pool,
    # one thread at workers = 1): the first, at its rule speed f1 D / 1 = 1.6 Hz x 25 m
    pk = doc["resonances"]["paper"]
    assert {p["output"] for p in pk} == {"deck_acc", "deflection"}
    for p in pk:
        assert (p["mode"], p["i"], p["valid"]) == (1, 1, False)
        assert p["rule_speed_kmh"] == pytest.approx(144.0)


def test_bad_keys_and_values_name_the_key(tmp_path, capsys):
    p = tmp_path / "a.toml"
    p.write_text('[assess]\nspeed_step_kmh = -5\ntrack = "gravel"\ncolour = 1\n')
    with pytest.raises(AssessConfigError, match=r"speed_step_kmh: expected a number > 0") as e:
        load_assess_config(p)
    assert "track: expected one of 'ballasted', 'direct'" in str(e.value)
    assert "colour: unknown key" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(AssessConfigError, match=r"--trains \(trains\): train: unknown train 'x'"):
        load_assess_config(overrides={"trains": (["x"], "--trains")})
    assert cli.main(["assess", str(p), "-o", str(tmp_path / "o")]) == 2
    assert cli.main(["assess", "--alpha", "big", "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "--alpha (alpha): expected a number, got 'big'" in err[1]
    assert not (tmp_path / "o").exists()


def test_rail_spacing_from_the_modes_file_else_the_default_with_a_warning(tmp_path, caplog,
                                                                           assessed):
    """The rails' spacing recorded in the modes file's meta (rebuild-modes writes it) survives
    ModalBridge.save/load and is what assess uses; a file without it falls back to 1.505 m
    with a warning (the fixture's file: the run records the spacing it used)."""
    from interaction.study.assess import rail_spacing_of

    b = two_rail_beam()
    b.meta.update(rail_y=[0.8, -0.8], rail_spacing=1.6)
    b.save(tmp_path / "modes.npz")
    loaded = ModalBridge.load(tmp_path / "modes.npz")
    with caplog.at_level("WARNING"):
        assert rail_spacing_of(loaded) == 1.6 and rail_spacing_of(loaded, 1.435) == 1.435
    assert "transverse positions" not in caplog.text
    old = two_rail_beam()
    assert "rail_spacing" not in old.meta
    with caplog.at_level("WARNING"):
        assert rail_spacing_of(old) == 1.505
    assert "does not record the rails' transverse positions" in caplog.text
    _, out = assessed
    doc = json.loads((out / "assessment.json").read_text())
    assert doc["inputs"]["rail_spacing_m_used"] == 1.505


def test_refinement_locates_each_resonance_and_skips_the_ripples():
    # two resonances (203 and 300 km/h) on a rippling curve: each is found within 1 km/h, the
    # 1-2 % ripples between them are no resonance (the study's 5 % prominence rule) and get no
    # passage; the last speed, still rising, is kept
    from interaction.study.assess_peaks import refine_speeds

    def f(v):
        return (10 * np.exp(-((v - 300.3) / 9) ** 2) + 5 * np.exp(-((v - 202.6) / 9) ** 2)
                + 1 + 0.004 * v + 0.02 * np.sin(v / 2.2))

    asked = []

    def run(items):
        asked.extend(items)
        return {(n, v): {"acc_max": np.array([f(v * 3.6)]), "disp_max": np.array([f(v * 3.6)]),
                         "disp_min": np.array([0.0])} for n, v in items}

    grid = np.arange(150.0, 420.1, 5.0)
    peaks = refine_speeds(run, ["t"], grid, 5.0, 1.0, 150.0, 420.0)["t"]
    acc = [p for p in peaks if p["output"] == "deck_acc"]
    assert len(acc) == 3
    fine = np.arange(150.0, 420.0, 0.01)
    for p, (a, b) in zip(acc[:2], ((190.0, 215.0), (290.0, 310.0))):
        on = (fine >= a) & (fine <= b)
        true = fine[on][np.argmax(f(fine[on]))]            # the curve's own maximum there
        assert abs(p["speed_kmh"] - true) <= 1.0 and p["h_kmh"] <= 1.0
    assert 415.0 <= acc[2]["speed_kmh"] <= 420.0          # the rising end, refined inwards
    # beyond the grid at most 4 speeds for each of the three peaks (measured: 8 in all, three
    # around each interior peak's log-parabola vertex, two stepping in from the rising end; the
    # same speeds serve both outputs); the ripples' local maxima would each have asked for more
    from interaction.study.assess_peaks import local_maxima

    ripples = len(local_maxima(f(grid), min_prominence=0.0)) - 3
    assert ripples >= 5
    assert grid.size < len(asked) <= grid.size + 3 * 4


def test_the_largest_peak_near_the_range_end_is_refined():
    # the reference girder's HSLM-A1 deck acceleration, 404-420 km/h: 14.7, 17.5, 21.9 (414),
    # 21.6, 21.2 m/s² at the last speed, 3.5 % under the peak: the study's prominence counts
    # that fall and took the curve's largest value for a ripple; with the range's end left
    # open it is bracketed within 1 km/h like any other
    from interaction.study.assess_peaks import local_maxima, refine_speeds
    from interaction.resonance.peaks import relative_prominence

    def f(v):
        return 10 + 12 * np.exp(-((v - 415.6) / 14.0) ** 2) + 0.01 * v

    grid = np.append(np.arange(144.0, 420.0, 5.0), 420.0)
    y = f(grid)
    i = int(np.argmax(y))
    assert grid[i] == 414.0 and 0 < 1 - y[-1] / y[i] < 0.05
    assert relative_prominence(y, i) < 0.05 and relative_prominence(y, i, open_ends=True) == np.inf
    assert i in local_maxima(y)

    def run(items):
        return {(n, v): {"acc_max": np.array([f(v * 3.6)]), "disp_max": np.array([0.0]),
                         "disp_min": np.array([0.0])} for n, v in items}
    acc = [p for p in refine_speeds(run, ["t"], grid, 5.0, 1.0, 144.0, 420.0)["t"]
           if p["output"] == "deck_acc"]
    fine = np.arange(400.0, 420.0, 0.01)
    true = fine[np.argmax(f(fine))]
    top = max(acc, key=lambda p: p["value"])
    assert abs(top["speed_kmh"] - true) <= 1.0 and top["h_kmh"] <= 1.0
