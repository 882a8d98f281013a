"""Vertical track irregularity profiles.

Spectral representation (Shinozuka): a one-sided PSD ``S(Omega)`` (m^2/(rad/m)) in the
wavelength band ``[lambda_min, lambda_max]`` is sampled as

    r(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k),
    Omega_k = k dOmega, dOmega = 2 pi / length,  phi_k ~ U(0, 2 pi) (seeded),

so the variance is ``int S dOmega`` over the band and the profile is exactly periodic
with period ``length`` (used beyond it).  It is evaluated by an inverse FFT on a grid of
spacing <= lambda_min/16 and linearly interpolated (error < 0.5 % at lambda_min).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .errors import IrregularityError

GERMAN_AV = {"low": 4.032e-7, "high": 1.080e-6}
GERMAN_WC, GERMAN_WR = 0.8246, 0.0206
FRA_AV_CM2 = {1: 1.2107, 2: 1.0181, 3: 0.6816, 4: 0.5376, 5: 0.2095, 6: 0.0339}
FRA_WC, FRA_K = 0.8245, 0.25


def german_psd(omega, level="low"):
    """German vertical profile PSD ``Av Wc^2 / ((W^2 + Wr^2)(W^2 + Wc^2))``, m^2/(rad/m).

    Parameters
    ----------
    omega : array_like
        Spatial circular frequency Omega, rad/m.
    level : {"low", "high"}
        Low (Av = 4.032e-7) or high (Av = 1.080e-6) disturbance.
    """
    if level not in GERMAN_AV:
        raise IrregularityError(f"level: expected 'low' or 'high', got {level!r}")
    w = np.asarray(omega, float)
    return GERMAN_AV[level] * GERMAN_WC**2 / ((w**2 + GERMAN_WR**2) * (w**2 + GERMAN_WC**2))


def fra_psd(omega, cls=6):
    """FRA vertical profile PSD ``k Av Wc^2 / (W^2 (W^2 + Wc^2))``, m^2/(rad/m), classes 1-6."""
    if cls not in FRA_AV_CM2 or isinstance(cls, bool):
        raise IrregularityError(f"cls: expected an FRA track class 1..6, got {cls!r}")
    w = np.asarray(omega, float)
    av = FRA_AV_CM2[cls] * 1e-4
    return FRA_K * av * FRA_WC**2 / (w**2 * (w**2 + FRA_WC**2))


@dataclass
class Irregularity:
    """A vertical rail profile ``r(x)`` (m, positive up) along global X.

    Attributes
    ----------
    x : ndarray, shape (n,)
        Grid, m (uniform for spectral samples).
    z : ndarray, shape (n,)
        Elevation, m.
    periodic : bool
        True for spectral samples (period ``x[-1] - x[0] + dx``); False for measured
        profiles, which must cover the run.
    psd : callable or None
        The target one-sided PSD, for checks.
    band : tuple (lambda_min, lambda_max) or None
    meta : dict
    """

    x: np.ndarray
    z: np.ndarray
    periodic: bool = False
    psd: object = None
    band: tuple | None = None
    meta: dict = field(default_factory=dict)

    @classmethod
    def spectral(cls, psd, length, seed=None, wavelengths=(0.5, 80.0), x0=0.0, meta=None):
        """Sample a profile from a one-sided PSD by the spectral representation.

        Parameters
        ----------
        psd : callable
            ``S(Omega)``, m^2/(rad/m), Omega in rad/m.
        length : float
            Period of the sample, m (sets dOmega = 2 pi / length).
        seed : int or None
            Seed of the random phases (numpy default_rng): same seed, same profile.
        wavelengths : (float, float)
            Band ``(lambda_min, lambda_max)``, m; components outside are dropped.
        x0 : float
            Global X of the start of the sample, m.
        """
        length = _positive("length", length)
        lmin, lmax = (float(w) for w in wavelengths) if np.size(wavelengths) == 2 else (None, None)
        if lmin is None or not (0 < lmin < lmax):
            raise IrregularityError(f"wavelengths: expected (lambda_min, lambda_max) with "
                                    f"0 < lambda_min < lambda_max, got {wavelengths!r}")
        if lmax > length:
            raise IrregularityError(f"length: {length} m is shorter than the longest wavelength "
                                    f"lambda_max = {lmax} m")
        dW = 2 * np.pi / length
        n = 1 << int(np.ceil(np.log2(16 * length / lmin)))
        k = np.arange(n // 2 + 1)
        W = k * dW
        inband = (W >= 2 * np.pi / lmax) & (W <= 2 * np.pi / lmin)
        rng = np.random.default_rng(seed)
        phase = rng.uniform(0.0, 2 * np.pi, size=k.size)
        amp = np.zeros(k.size)
        amp[inband] = np.sqrt(2.0 * psd(W[inband]) * dW)
        # r_j = sum_k amp_k cos(W_k x_j + phi_k) = Re(sum_k amp_k e^{i phi_k} e^{2 pi i k j / n})
        spec = np.zeros(n, dtype=complex)
        spec[: k.size] = amp * np.exp(1j * phase)
        z = np.real(np.fft.ifft(spec)) * n
        x = x0 + np.arange(n) * (length / n)
        return cls(x=x, z=z, periodic=True, psd=psd, band=(lmin, lmax),
                   meta={"seed": seed, "length": length, **(meta or {})})

    @classmethod
    def german(cls, level="low", length=1200.0, seed=None, wavelengths=(0.5, 80.0), x0=0.0):
        """German low/high-disturbance vertical profile, seeded (the PSD of :func:`german_psd`:
        the track spectrum of the German high-speed network, as used in train-bridge studies
        e.g. by Zhai and by Li & Wu 2018; low disturbance for high-speed lines).

        Examples
        --------
        >>> irr = Irregularity.german(level="low", length=1200.0, seed=1)
        >>> irr.elevation([0.0, 10.0]).shape
        (2,)
        """
        german_psd(1.0, level)
        return cls.spectral(lambda w: german_psd(w, level), length, seed, wavelengths, x0,
                            meta={"kind": "german", "level": level})

    @classmethod
    def fra(klass, cls=6, length=1200.0, seed=None, wavelengths=(0.5, 80.0), x0=0.0):
        """FRA class 1-6 vertical profile, seeded (the PSD of :func:`fra_psd`: the US Federal
        Railroad Administration track classes).

        Examples
        --------
        >>> Irregularity.fra(cls=6, length=500.0, seed=2).meta["class"]
        6
        """
        fra_psd(1.0, cls)
        return klass.spectral(lambda w: fra_psd(w, cls), length, seed, wavelengths, x0,
                              meta={"kind": "fra", "class": cls})

    @classmethod
    def from_profile(cls, x, z, meta=None):
        """A measured/prescribed profile: elevation ``z`` (m) at increasing ``x`` (m)."""
        x = np.asarray(x, float)
        z = np.asarray(z, float)
        if x.ndim != 1 or x.shape != z.shape or x.size < 2:
            raise IrregularityError(f"z: expected as many values as x (>= 2), got {z.shape} and {x.shape}")
        if np.any(np.diff(x) <= 0) or not (np.all(np.isfinite(x)) and np.all(np.isfinite(z))):
            raise IrregularityError("x: expected finite, strictly increasing stations")
        return cls(x=x, z=z, periodic=False, meta=meta or {"kind": "profile"})

    @classmethod
    def from_csv(cls, path):
        """A measured profile from a CSV file with columns ``x`` (m), ``z`` (m); header optional."""
        try:
            data = np.genfromtxt(path, delimiter=",", comments="#", names=None)
        except OSError as exc:
            raise IrregularityError(f"path: cannot read {str(path)!r}: {exc}") from exc
        data = np.atleast_2d(data)
        data = data[~np.all(np.isnan(data), axis=1)]
        if data.ndim != 2 or data.shape[1] < 2 or np.isnan(data[:, :2]).any():
            raise IrregularityError(f"path: {str(path)!r} must have two numeric columns x, z (m)")
        return cls.from_profile(data[:, 0], data[:, 1], meta={"kind": "csv", "path": str(path)})

    # ------------------------------------------------------------------ evaluate
    @property
    def period(self) -> float:
        return float(self.x[-1] - self.x[0] + (self.x[1] - self.x[0]))

    def elevation(self, x) -> np.ndarray:
        """Profile elevation at ``x`` (m), linear between grid points.

        Raises
        ------
        IrregularityError
            A non-periodic profile is asked outside its range.
        """
        x = np.asarray(x, float)
        if self.periodic:
            s = np.mod(x - self.x[0], self.period)
            xp = np.append(self.x - self.x[0], self.period)
            zp = np.append(self.z, self.z[0])
            return np.interp(s, xp, zp)
        if x.size and (x.min() < self.x[0] - 1e-9 or x.max() > self.x[-1] + 1e-9):
            raise IrregularityError(f"x: the profile covers [{self.x[0]}, {self.x[-1]}] m, the run "
                                    f"needs [{x.min():.3f}, {x.max():.3f}] m")
        return np.interp(x, self.x, self.z)

    def under_wheels(self, x_front, offsets) -> np.ndarray:
        """Elevation under wheels that move together: ``z(x_front[n] + offsets[k])``, m.

        The same values as :meth:`elevation` of the positions (linear between grid points,
        np.interp's formula; clamped at the ends of a non-periodic profile: its caller checks
        the positions it uses), found by walking each wheel along the grid instead of
        searching for every position: a passage asks for ~10^6 positions.

        Parameters
        ----------
        x_front : ndarray, shape (n_steps,)
            The front's position at each step, m, non-decreasing.
        offsets : ndarray, shape (n_wheels,)
            Each wheel's position relative to the front, m.

        Returns
        -------
        ndarray, shape (n_steps, n_wheels)

        Examples
        --------
        >>> irr = Irregularity.from_profile([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
        >>> irr.under_wheels(np.array([0.5, 1.0, 1.5]), np.array([0.0, 0.25])).tolist()
        [[0.5, 0.75], [1.0, 0.75], [0.5, 0.25]]
        """
        xf = np.asarray(x_front, float)
        off = np.asarray(offsets, float)
        if self.periodic:
            xp = np.append(self.x - self.x[0], self.period)
            zp = np.append(self.z, self.z[0])
            return _walk_profile(xp, zp, self.period, xf - self.x[0], off)
        return _walk_profile(self.x, self.z, 0.0, xf, off)


@njit(cache=True)
def _walk_profile(xp, zp, period, x_front, off):
    """``np.interp`` of ``(xp, zp)`` at ``x_front[n] + off[k]`` (wrapped into ``[0, period)``
    when ``period > 0``), each wheel's grid interval carried from one step to the next."""
    n, m = x_front.shape[0], off.shape[0]
    npt = xp.shape[0]
    h = 4.0 * (xp[1] - xp[0])
    out = np.empty((n, m))
    j = np.zeros(m, dtype=np.int64)
    wrap = np.zeros(m)
    if period > 0.0:
        for k in range(m):
            wrap[k] = np.floor((x_front[0] + off[k]) / period) * period
    for i in range(n):
        for k in range(m):
            x = x_front[i] + off[k] - wrap[k]
            if period > 0.0:
                # the positions increase: the wrap moves on by whole periods (no division)
                while x >= period:
                    wrap[k] += period
                    x = x_front[i] + off[k] - wrap[k]
                if x < 0.0:
                    x = 0.0
            if x <= xp[0]:
                out[i, k] = zp[0]
                continue
            if x >= xp[npt - 1]:
                out[i, k] = zp[npt - 1]
                continue
            jk = j[k]
            if x < xp[jk] or x >= xp[jk + 1] + h:
                jk = np.searchsorted(xp, x, side="right") - 1
            while x >= xp[jk + 1]:
                jk += 1
            j[k] = jk
            out[i, k] = (zp[jk + 1] - zp[jk]) / (xp[jk + 1] - xp[jk]) * (x - xp[jk]) + zp[jk]
    return out


def _positive(name, v):
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise IrregularityError(f"{name}: expected a positive number, got {v!r}") from None
    if not np.isfinite(f) or f <= 0:
        raise IrregularityError(f"{name}: expected a positive number, got {v!r}")
    return f


@dataclass(frozen=True)
class IrregularitySpec:
    """How to make one irregularity sample per seed (``make(seed)`` runs in the worker).

    Attributes
    ----------
    kind : str
        ``"german"`` (level ``"low"``/``"high"``) or ``"fra"`` (level = class 1-6).
    level : str or int
    length : float
        Profile length, m (must cover the train's whole run).
    band : tuple of float
        ``(lambda_min, lambda_max)`` of the sample, m.

    Examples
    --------
    >>> irr = IrregularitySpec("german", "low", 800.0, (1.0, 80.0)).make(1)
    >>> irr.band
    (1.0, 80.0)
    """

    kind: str = "german"
    level: object = "low"
    length: float = 1500.0
    band: tuple = (1.0, 80.0)

    def make(self, seed):
        """The irregularity sample of ``seed`` (an :class:`interaction.Irregularity`).

        Parameters
        ----------
        seed : int
            Seed of the random phases; the same seed gives the same profile.

        Returns
        -------
        Irregularity
            A sample of the German (:func:`interaction.german_psd`) or FRA
            (:func:`interaction.fra_psd`) spectrum over the wavelengths ``band``, m.

        Raises
        ------
        IrregularityError
            An unknown ``kind``.

        Examples
        --------
        >>> IrregularitySpec("fra", 6, 800.0, (1.0, 80.0)).make(3).band
        (1.0, 80.0)
        """
        if self.kind == "german":
            return Irregularity.german(level=self.level, length=self.length, seed=int(seed),
                                       wavelengths=tuple(self.band))
        if self.kind == "fra":
            return Irregularity.fra(cls=int(self.level), length=self.length, seed=int(seed),
                                    wavelengths=tuple(self.band))
        raise IrregularityError(f"irregularity kind must be 'german' or 'fra', got {self.kind!r}")
