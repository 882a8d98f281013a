"""Per-train series over speed for ``train-bridge assess``: each stored passage reduced to the
quantities the checks compare (deck acceleration, twist, dynamic factors, stresses, car-body
acceleration, unloading), with each result's validity."""

from __future__ import annotations

import numpy as np

from .codes import impact_factor

__all__ = ["axle_series", "car_series"]


def _stress_valid(smax, smin, limit):
    if limit is None or np.size(smax) == 0:
        return True
    return bool(max(np.max(np.abs(smax)), np.max(np.abs(smin))) <= limit)


def axle_series(results, speeds, stress_limit=None):
    """Stack the moving-load passages of one train over ``speeds`` (m/s, ascending).

    Returns
    -------
    dict
        ``speeds`` (n_v,), m/s; ``disp_max``, ``disp_min``, ``stat_max``, ``stat_min``,
        ``acc_max`` (n_v, n_rails, n_pts); ``twist_max`` (n_v, n_tw), m; ``stress_*``
        (n_v, n_s); ``mode_peaks`` (n_v, 2, n_modes); ``x``, ``twist_x``; the per-speed maxima
        ``deck_acc``, ``deflection``, ``twist_mm``, ``phi_dyn`` and ``valid`` (n_v,).
    """
    R = [results[v] for v in speeds]
    s = {"kind": "axles", "speeds": np.asarray(speeds, dtype=float), "x": R[0]["x"],
         "twist_x": R[0]["twist_x"]}
    for f in ("disp_max", "disp_min", "stat_max", "stat_min", "acc_max", "twist_max",
              "stress_max", "stress_min", "stress_stat_max", "stress_stat_min"):
        s[f] = np.stack([r[f] for r in R])
    s["mode_peaks"] = np.stack([r["mode_peaks"] for r in R])
    dyn = np.maximum(np.abs(s["disp_max"]), np.abs(s["disp_min"]))
    st = np.maximum(np.abs(s["stat_max"]), np.abs(s["stat_min"]))
    big = st >= 0.1 * st.max(axis=(1, 2), keepdims=True)     # the supports' ratio is noise
    with np.errstate(divide="ignore", invalid="ignore"):
        s["phi_dyn_st"] = np.where(big & (st > 0), dyn / st - 1.0, np.nan)
    s["deck_acc"] = s["acc_max"].reshape(len(R), -1).max(axis=1)
    s["deflection"] = dyn.reshape(len(R), -1).max(axis=1)
    s["twist_mm"] = (s["twist_max"].max(axis=1) * 1e3 if s["twist_max"].shape[1]
                     else np.full(len(R), np.nan))
    s["phi_dyn"] = np.nanmax(s["phi_dyn_st"].reshape(len(R), -1), axis=1)
    s["valid"] = np.array([_stress_valid(r["stress_max"], r["stress_min"], stress_limit)
                           for r in R])
    s["lift_off"] = np.zeros(len(R), dtype=bool)
    return s


def car_series(results, speeds, static, stress_limit=None):
    """Stack the interaction passages of one car train (maxima at the outputs, car bodies).

    ``static``: the train's static reference histories (``disp/<obs>``, ``stress/<name>``).
    Returns a dict as :func:`axle_series` with ``deck_acc`` (filtered, the largest over the
    observation outputs), ``deflection``, ``car_acc``, ``unloading``, ``impact`` (the
    largest stress impact factor), ``phi_dyn`` (deflection at the observation outputs),
    ``lift_off`` and ``valid``.
    """
    R = [results[v] for v in speeds]
    keys = sorted(R[0])

    def stack(prefix):
        ks = [k for k in keys if k.startswith(prefix)]
        return ks, np.array([[float(np.ravel(r[k])[0]) for k in ks] for r in R])
    s = {"kind": "cars", "speeds": np.asarray(speeds, dtype=float)}
    s["obs"], acc = stack("max:acc_filtered/")
    _, disp = stack("max:disp/")
    s["obs"] = [k[len("max:acc_filtered/"):] for k in s["obs"]]
    s["deck_acc"], s["deck_acc_obs"] = acc.max(axis=1), acc.argmax(axis=1)
    s["deflection"], s["disp_obs"] = disp.max(axis=1), disp
    names, smax = stack("max:stress_max/")
    _, smin = stack("max:stress_min/")
    s["stress_names"] = [k[len("max:stress_max/"):] for k in names]
    s["stress_max"], s["stress_min"] = smax, smin
    one = lambda k, d: np.array([float(np.ravel(r.get(k, [d]))[0]) for r in R])
    s["car_acc"] = one("max:car_acc", np.nan)
    s["unloading"] = one("max:unloading", np.nan)
    s["contact_force_min"] = one("max:contact_force_min", np.inf)
    s["lift_off"] = s["contact_force_min"] <= 0.0
    imp = np.full((len(R), len(s["stress_names"])), np.nan)
    for i, n in enumerate(s["stress_names"]):
        ref = static.get(f"stress/{n}")
        if ref is not None and np.max(np.abs(ref)) > 0:
            imp[:, i] = impact_factor(smax[:, i], smin[:, i], ref)
    s["impact"] = imp
    pd = np.full(disp.shape, np.nan)
    for i, n in enumerate(s["obs"]):
        ref = static.get(f"disp/{n}")
        if ref is not None and np.max(np.abs(ref)) > 0:
            pd[:, i] = disp[:, i] / np.max(np.abs(ref)) - 1.0
    s["phi_dyn_obs"] = pd
    s["phi_dyn"] = np.nanmax(pd, axis=1) if np.isfinite(pd).any() else np.full(len(R), np.nan)
    s["twist_mm"] = np.full(len(R), np.nan)
    s["valid"] = ~s["lift_off"] & np.array([_stress_valid(a, b, stress_limit)
                                            for a, b in zip(smax, smin)])
    return s
