"""The resonances predicted from a modal passage: the peaks of its response over the speeds.

A peak of :attr:`interaction.resonance.passage.ModalPassage.acc_amp` (the deck response per
speed) is a resonance when it is prominent enough; it is attributed to the mode that carries
it and to the order ``j`` of the paper's eq. 16 (``V = f d / j``) nearest to its speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .closed_form import ResonanceInputError
from .passage import ModalPassage  # noqa: F401 - the namespace of the doctests

__all__ = ["relative_prominence", "ResonancePeak", "resonance_peaks"]


@dataclass(frozen=True)
class ResonancePeak:
    """A resonance predicted from a :class:`ModalPassage`.

    Attributes
    ----------
    speed : float
        Speed of the peak of the predicted response, m/s.
    response : float
        Predicted response there (SRSS of the modal resonant accelerations), m/s².
    interior : bool
        False when the largest value sits at an end of the speeds evaluated (the response is
        still rising or falling there: no resonance peak inside).
    mode : int
        Index (0-based) of the mode that resonates there: of the modes whose own response has
        a maximum within one speed of the peak, the largest; else the largest contributor.
    freq_hz : float
        Its frequency, Hz.
    share : float
        Its share of the response, ``acc_amp[mode] / response`` (the SRSS).
    j : int
        Harmonic of eq. 16 nearest to ``f d / speed`` (the load train's j-th line).
    speed_eq16 : float
        ``f d / j`` of that mode, m/s.
    prominence : float
        Relative topographic prominence of the peak: how far the response falls on either
        side, as a fraction of its value, before it rises above it again or the speeds end
        (the smaller side); 0 at an end of the speeds.
    """

    speed: float
    response: float
    interior: bool
    mode: int
    freq_hz: float
    share: float
    j: int
    speed_eq16: float
    prominence: float = 0.0

    @property
    def speed_kmh(self):
        """The speed, km/h."""
        return self.speed * 3.6


def relative_prominence(a, i, open_ends=False):
    """Relative topographic prominence of ``a[i]``: the smaller of the falls to the lowest
    value on each side before the curve rises above ``a[i]`` again, over ``a[i]``; 0 at the
    ends (see :class:`ResonancePeak`).

    With ``open_ends`` a side that reaches the end of the curve before rising above ``a[i]``
    does not count (the curve is a range cut out of a longer one and may fall further beyond
    it); both sides open (the curve's largest value): ``inf``.

    Parameters
    ----------
    a : ndarray, shape (n,)
        A response against speed, > 0 at ``i``.
    i : int
    open_ends : bool

    Returns
    -------
    float

    Examples
    --------
    >>> relative_prominence(np.array([1.0, 4.0, 3.0, 3.2, 0.5]), 1)   # falls to 1 and to 0.5
    0.75
    >>> round(relative_prominence(np.array([1.0, 4.0, 3.0, 3.2, 0.5]), 3), 4)  # 3.2 -> 3.0
    0.0625
    >>> y = np.array([1.0, 3.0, 2.0, 4.0, 3.9, 3.85])
    >>> relative_prominence(y, 1, open_ends=True), relative_prominence(y, 3, open_ends=True)
    (0.3333333333333333, inf)
    """
    if i <= 0 or i >= a.size - 1 or a[i] <= 0:
        return 0.0
    drops = []
    for side in (a[i::-1], a[i:]):
        higher = np.flatnonzero(side > a[i])
        if higher.size or not open_ends:
            seg = side[: higher[0]] if higher.size else side
            drops.append(a[i] - seg.min())
    return float(min(drops) / a[i]) if drops else float("inf")


def resonance_peaks(passage, d, rel_height=0.0, min_prominence=0.05):
    """The largest predicted response and the resonance peaks of ``passage.srss()`` over speed.

    Parameters
    ----------
    passage : ModalPassage
        Speeds ascending.
    d : float
        Load interval (vehicle length) for the harmonic ``j = round(f d / V)``, m.
    rel_height : float
        Keep local maxima at least this fraction of the largest value.
    min_prominence : float
        Keep local maxima whose relative prominence is at least this: the SRSS over a dense
        spectrum ripples by 1-2 % where no mode resonates (default 5 %).

    Returns
    -------
    (ResonancePeak, list of ResonancePeak)
        The overall maximum (``interior`` False if at an end; its ``prominence`` says whether
        it is a resonance peak) and the prominent interior local maxima in ascending speed.

    Raises
    ------
    ResonanceInputError
        ``d`` <= 0 or speeds not strictly increasing.

    Examples
    --------
    >>> mp = ModalPassage(speeds=np.array([10., 20., 30., 40.]), modes=np.array([0]),
    ...                   freq_hz=np.array([1.0]), q_amp=np.zeros((4, 1)), q_free=np.zeros((4, 1)),
    ...                   acc_amp=np.array([[1.], [3.], [2.], [2.5]]))
    >>> top, peaks = resonance_peaks(mp, 20.0)
    >>> top.speed, top.interior, top.j, [p.speed for p in peaks]
    (20.0, True, 1, [20.0])
    """
    if d <= 0:
        raise ResonanceInputError(f"load interval d must be > 0 m, got {d!r}")
    v = np.asarray(passage.speeds, dtype=float)
    if v.size > 1 and np.any(np.diff(v) <= 0):
        raise ResonanceInputError("passage speeds must be strictly increasing")
    a = passage.srss()

    acc = passage.acc_amp
    # each mode's own interior maxima over speed
    own_max = np.zeros(acc.shape, dtype=bool)
    if v.size > 2:
        own_max[1:-1] = (acc[1:-1] > acc[:-2]) & (acc[1:-1] >= acc[2:])

    def peak(i, interior):
        """The :class:`ResonancePeak` at speed index ``i``."""
        # the mode that makes the peak: among the modes with a maximum of their own within
        # one speed of i, the largest there (a mode rising through the whole range may be
        # the largest contributor without being the one that resonates here)
        near = own_max[max(i - 1, 0):i + 2].any(axis=0) if interior else np.zeros(acc.shape[1], bool)
        own = np.flatnonzero(near)
        m = int(own[np.argmax(acc[i, own])]) if own.size else int(np.argmax(acc[i]))
        f = float(passage.freq_hz[m])
        j = max(1, int(round(f * d / v[i])))
        return ResonancePeak(speed=float(v[i]), response=float(a[i]), interior=bool(interior),
                             mode=int(passage.modes[m]), freq_hz=f,
                             share=float(passage.acc_amp[i, m] / a[i]) if a[i] > 0 else 0.0,
                             j=j, speed_eq16=f * d / j, prominence=relative_prominence(a, i))

    i_top = int(np.argmax(a))
    top = peak(i_top, 0 < i_top < v.size - 1)
    loc = [i for i in range(1, v.size - 1)
           if a[i] > a[i - 1] and a[i] >= a[i + 1] and a[i] >= rel_height * a.max()
           and relative_prominence(a, i) >= min_prominence]
    return top, [peak(i, True) for i in loc]
