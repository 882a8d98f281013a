"""The result store: cache keys, and the files a sweep leaves behind.

Every stored result (one speed's maxima and histories, the static reference, the resonance
prediction) is written, atomically, to a file whose name carries the first 12 hex digits of
the hash of everything that determines it, and which holds the whole hash in its metadata. A
run that finds a file with the hash it would compute loads it instead: an interrupted sweep
resumes where it stopped, a finished one recomputes nothing, and a file made from other inputs
is never taken for a current one, nor overwritten.

The hash covers the inputs (bridge arrays, train, speed, irregularity, seeds, solver options)
and the code: the source of every module that computes a stored number
(:data:`COMPUTING_MODULES`), because the package version does not change between commits.
User callables (an irregularity factory) are hashed by their code, constants, defaults and
closure, not by their name.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import logging
import time
import types
from pathlib import Path

import numpy as np

from fem.files import atomic_write, source_fingerprint

__all__ = ["COMPUTING_MODULES", "FORMAT_VERSION", "fingerprint", "digest", "code_fingerprint",
           "bridge_hash", "save_arrays", "load_arrays", "write_manifest", "read_manifests",
           "package_version"]

log = logging.getLogger(__name__)

FORMAT_VERSION = 2

#: The modules whose code computes each kind of stored result.
MODULES = {
    "track": ("interaction.solver.track", "interaction.solver.modal_bridge", "interaction.solver.residual",
              "interaction.solver.track_lines", "cms.contract"),
    "wavelengths": ("cms.wavelengths",),
    "dispersion": ("cms.wavelengths", "interaction.resonance.dispersion", "interaction.study.mechanism"),
    "prediction": ("interaction.resonance.passage", "interaction.resonance.peaks", "interaction.study.prediction",
                   "interaction.resonance.closed_form",
                   "interaction.study.layout", "interaction.solver.modal_bridge", "interaction.solver.track_lines",
                   "interaction.solver.trains", "interaction.solver.vehicles"),
    "static": ("interaction.solver.static", "interaction.solver.simulate", "interaction.solver.prepare",
               "interaction.solver.time_grid", "interaction.solver.integrator",
               "interaction.solver.integrator_steps", "interaction.solver.integrator_coupled",
               "interaction.solver.integrator_state", "interaction.solver.integrator_vehicles",
               "interaction.solver.residual", "interaction.solver.contact",
               "interaction.solver.modal_bridge", "interaction.solver.track_lines", "interaction.solver.trains",
               "interaction.solver.vehicles"),
    "speed": ("interaction.solver.simulate", "interaction.solver.prepare", "interaction.solver.time_grid",
              "interaction.solver.integrator", "interaction.solver.integrator_steps",
              "interaction.solver.integrator_coupled", "interaction.solver.integrator_state",
              "interaction.solver.integrator_vehicles",
              "interaction.solver.residual", "interaction.solver.contact",
              "interaction.solver.vehicles", "interaction.solver.trains", "interaction.solver.irregularity",
              "interaction.solver.modal_bridge", "interaction.solver.track_lines", "interaction.solver.results",
              "interaction.study.codes",
              "interaction.study.maxima", "interaction.study.sweep", "interaction.study.scenario",
              "interaction.study.layout", "interaction.study.speeds"),
}
MODULES["buildup"] = MODULES["speed"] + ("interaction.resonance.buildup",
                                         "interaction.resonance.saturation",
                                         "interaction.study.buildup_run")

#: Every module that computes a number the store keeps.
COMPUTING_MODULES = tuple(sorted({m for mods in MODULES.values() for m in mods}))


def _feed(h, obj, depth=0):
    """Feed a deterministic byte representation of ``obj`` into the hash ``h``."""
    if depth > 40:
        raise ValueError("object nested too deeply to hash")
    d = depth + 1
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(str((a.dtype.str, a.shape)).encode())
        h.update(a.tobytes() if a.dtype != object else repr(a.tolist()).encode())
    elif isinstance(obj, dict):
        h.update(f"dict{len(obj)}".encode())
        for k in sorted(obj, key=str):
            h.update(str(k).encode())
            _feed(h, obj[k], d)
    elif isinstance(obj, (list, tuple)):
        h.update(f"seq{len(obj)}".encode())
        for o in obj:
            _feed(h, o, d)
    elif isinstance(obj, (str, bytes, int, float, bool, complex, type(None), np.generic)):
        h.update(repr(obj).encode())
    elif isinstance(obj, types.CodeType):
        h.update(obj.co_code)
        h.update(repr(obj.co_names).encode())
        for c in obj.co_consts:
            _feed(h, c, d)
    elif isinstance(obj, functools.partial):
        h.update(b"partial")
        _feed(h, obj.func, d)
        _feed(h, obj.args, d)
        _feed(h, obj.keywords, d)
    elif isinstance(obj, types.MethodType):
        _feed(h, obj.__func__, d)
        _feed(h, obj.__self__, d)
    elif isinstance(obj, types.FunctionType):
        # by code, not by name: two lambdas with other bodies hash differently
        h.update(f"{obj.__module__}.{obj.__qualname__}".encode())
        _feed(h, obj.__code__, d)
        _feed(h, obj.__defaults__, d)
        _feed(h, obj.__kwdefaults__, d)
        cells = [c.cell_contents for c in (obj.__closure__ or ())]
        _feed(h, cells, d)
    elif isinstance(obj, type):
        h.update(f"{obj.__module__}.{obj.__qualname__}".encode())
    elif isinstance(obj, (types.BuiltinFunctionType, np.ufunc)):
        # compiled functions: their qualified name is their identity
        h.update(f"{getattr(obj, '__module__', '')}.{getattr(obj, '__qualname__', obj.__name__)}"
                 .encode())
    elif hasattr(obj, "__dict__") or hasattr(type(obj), "__slots__"):
        # dataclass-like objects (Train, Vehicle, Irregularity): their fields, recursively
        h.update(f"{type(obj).__module__}.{type(obj).__qualname__}".encode())
        state = dict(vars(obj)) if hasattr(obj, "__dict__") else {}
        for cls in type(obj).__mro__:
            for k in getattr(cls, "__slots__", ()):
                if hasattr(obj, k):
                    state[k] = getattr(obj, k)
        _feed(h, {k: v for k, v in state.items() if not k.startswith("_")}, d)
    else:
        # a repr may hold a memory address: no key can be trusted on it
        raise TypeError(f"cannot make a cache key of a {type(obj).__name__}: pass data "
                        "(numbers, arrays, containers, dataclasses, functions)")


def fingerprint(obj) -> str:
    """SHA-256 of ``obj`` by content (arrays, containers, dataclass-like objects, functions).

    Arrays by dtype, shape and bytes; dicts by sorted key; objects by class name and public
    fields; functions by code, constants, defaults and closure (not by name).

    Parameters
    ----------
    obj : object
        Numbers, strings, arrays, lists, tuples, dicts, dataclass-like objects, functions.

    Returns
    -------
    str
        64 hex digits.

    Raises
    ------
    TypeError
        An object that has no content to hash (its repr may hold a memory address).
    ValueError
        Nesting deeper than 40 levels.

    Examples
    --------
    >>> fingerprint(lambda s: s + 1) == fingerprint(lambda s: s + 2)
    False
    >>> fingerprint({"a": np.arange(3)}) == fingerprint({"a": np.arange(3)})
    True
    """
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def digest(parts: dict, kind: str) -> str:
    """The cache key of a stored result of ``kind`` (a key of :data:`MODULES`).

    Parameters
    ----------
    parts : dict
        Everything the result is computed from.
    kind : str
        ``"speed"``, ``"static"``, ``"prediction"``, ``"wavelengths"`` or ``"track"``: the code
        of its modules goes into the key, so an edit elsewhere does not invalidate it.

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> digest({"speed": 30.0}, "speed") == digest({"speed": 30.0}, "speed")
    True
    >>> digest({"speed": 30.0}, "speed") == digest({"speed": 31.0}, "speed")
    False
    """
    return fingerprint({"inputs": parts, "kind": kind, "code": code_fingerprint(MODULES[kind]),
                        "format": FORMAT_VERSION})


def code_fingerprint(modules=None) -> str:
    """SHA-256 of the source of ``modules`` (default :data:`COMPUTING_MODULES`).

    Parameters
    ----------
    modules : sequence of str, optional
        Dotted module names (:func:`fem.files.source_fingerprint`).

    Returns
    -------
    str
        64 hex digits.

    Examples
    --------
    >>> len(code_fingerprint(("interaction.study.codes",)))
    64
    """
    return source_fingerprint(*(modules or COMPUTING_MODULES))


def bridge_hash(bridge) -> str:
    """Hash of a ModalBridge's arrays (modes, rails, outputs, static correction and its stations).

    Parameters
    ----------
    bridge : ModalBridge

    Returns
    -------
    str
        64 hex digits (:func:`fingerprint` of ``bridge.as_dict()`` and ``flex_x``).

    Examples
    --------
    >>> from interaction.solver.modal_bridge import ModalBridge
    >>> b = ModalBridge.simply_supported(L=20.0, EI=1e10, mass_per_m=1e4, n_modes=2)
    >>> bridge_hash(b) == bridge_hash(ModalBridge.simply_supported(L=20.0, EI=1e10,
    ...                                                           mass_per_m=1e4, n_modes=3))
    False
    """
    return fingerprint({**bridge.as_dict(), "flex_x": getattr(bridge, "flex_x", None)})


@functools.cache       # the installed distribution's metadata: read once per process
def package_version() -> str:
    """The installed package version (``"unknown"`` when running from a bare checkout).

    Examples
    --------
    >>> isinstance(package_version(), str)
    True
    """
    try:
        from importlib.metadata import version

        return version("trainbridge")
    except Exception:  # noqa: BLE001 - not installed
        return "unknown"


def save_arrays(path, arrays: dict, meta: dict) -> None:
    """Write ``arrays`` and the JSON ``meta`` (with the version) to ``path`` (npz, atomically).

    Parameters
    ----------
    path : path
    arrays : dict of str -> ndarray
    meta : dict
        JSON-serialisable; ``meta["key"]`` is what :func:`load_arrays` checks.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.npz"
    >>> save_arrays(p, {"a": np.arange(3)}, {"key": "k1"})
    >>> load_arrays(p, "k1")[0]["a"].tolist(), load_arrays(p, "k2")
    ([0, 1, 2], None)
    """
    buf = io.BytesIO()
    m = {"version": package_version(), "format": FORMAT_VERSION, **meta}
    np.savez(buf, meta=np.array(json.dumps(m, default=str)), **arrays)
    atomic_write(path, buf.getvalue())


def load_arrays(path, key: str | None = None):
    """``(arrays, meta)`` of a file written by :func:`save_arrays`, or None.

    None when the file does not exist, cannot be read, or (with ``key``) was made from other
    inputs (its ``meta["key"]`` differs).

    Parameters
    ----------
    path : str or path-like
    key : str, optional
        The cache key the file must carry.

    Returns
    -------
    (dict of str -> ndarray, dict) or None
        The arrays and the metadata.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "bad.npz").write_bytes(b"not a zip")
    9
    >>> load_arrays(d / "missing.npz"), load_arrays(d / "bad.npz")
    (None, None)
    """
    p = Path(path)
    if not p.exists():
        return None
    try:
        with np.load(p, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if key is not None and meta.get("key") != key:
                return None
            return {k: z[k] for k in z.files if k != "meta"}, meta
    except Exception as e:  # noqa: BLE001 - a foreign or damaged file is recomputed, not trusted
        log.warning("ignoring unreadable stored result %s: %s", p, e)
        return None


def write_manifest(out_dir, sweep_id: str, info: dict) -> Path:
    """Write ``sweep_<id>.json`` (what a finished sweep consists of) atomically.

    Parameters
    ----------
    out_dir : path
    sweep_id : str
        The sweep's hash; the first 12 digits name the file.
    info : dict
        Speeds, seeds, the result files, the settings (JSON-serialisable).

    Returns
    -------
    Path
        The manifest written.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> write_manifest(d, "ab" * 32, {"speeds_kmh": [200.0]}).name
    'sweep_abababababab.json'
    >>> [m["speeds_kmh"] for _, m in read_manifests(d)]
    [[200.0]]
    """
    path = Path(out_dir) / f"sweep_{sweep_id[:12]}.json"
    body = {"sweep_id": sweep_id, "format": FORMAT_VERSION, "version": package_version(),
            "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"), **info}
    atomic_write(path, json.dumps(body, indent=2, default=str))
    return path


def read_manifests(out_dir, sweep_id=None) -> list:
    """``[(path, manifest dict), ...]`` in ``out_dir`` (ids starting with ``sweep_id`` if given).

    Parameters
    ----------
    out_dir : str or path-like
    sweep_id : str, optional
        A prefix of the sweep id (its first 12 digits are compared).

    Returns
    -------
    list of (Path, dict)
        Sorted by file name; empty when there is none.

    Examples
    --------
    >>> import tempfile
    >>> d = tempfile.mkdtemp()
    >>> for i in ("ab", "cd"):
    ...     _ = write_manifest(d, i * 32, {})
    >>> [p.name for p, _ in read_manifests(d, "cd")]
    ['sweep_cdcdcdcdcdcd.json']
    """
    d = Path(out_dir)
    mans = sorted(d.glob("sweep_*.json"))
    if sweep_id is not None:
        mans = [m for m in mans if m.stem[len("sweep_"):].startswith(str(sweep_id)[:12])]
    return [(m, json.loads(m.read_text())) for m in mans]
