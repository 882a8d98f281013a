"""Timing and memory helpers shared by the benchmark scripts."""

from __future__ import annotations

import resource
import threading
import time

import psutil


def _resident(proc) -> int:
    """Proportional set size of ``proc`` (its private pages plus its share of pages it shares
    with others: forked workers share their parent's arrays, and their plain RSS would count
    those once per worker), or its RSS where the system does not report it, bytes.

    Read from ``/proc/PID/smaps_rollup`` (one line per process) where it exists: psutil's
    ``memory_full_info`` parses the whole ``smaps``, which for a process of a few GB costs tens
    of milliseconds per read and holds the process's memory-map lock meanwhile."""
    try:
        with open(f"/proc/{proc.pid}/smaps_rollup") as f:
            for line in f:
                if line.startswith("Pss:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return proc.memory_full_info().pss
    except (AttributeError, psutil.AccessDenied):
        return proc.memory_info().rss


class PeakRSS:
    """Peak resident memory of this process and its worker processes while the block runs.

    Sampled every ``dt`` seconds, or less often when a sample is slow: the sampler sleeps at
    least 19 times the time its last sample took, so it takes at most 5 % of one core from
    the job it measures (reading the memory of a process tree of several GB takes
    milliseconds, and every 10 ms that slowed a 2-worker rebuild measurably). Each sample is
    the sum over the process tree of each process's proportional set size
    (:func:`_resident`), so a pool's workers count and pages they share count once;
    ``.peak`` in bytes, ``.wall`` the block's wall time in s."""

    def __init__(self, dt: float = 0.01):
        self.dt = dt

    def _rss(self):
        tot = _resident(self._proc)
        for c in self._proc.children(recursive=True):
            try:
                tot += _resident(c)
            except psutil.Error:      # a worker that ended between listing and reading
                pass
        return tot

    def __enter__(self):
        self._proc = psutil.Process()
        self.peak = self._rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        self.t0 = time.perf_counter()
        return self

    def _sample(self):
        while not self._stop.is_set():
            t = time.perf_counter()
            self.peak = max(self.peak, self._rss())
            self._stop.wait(max(self.dt, 19.0 * (time.perf_counter() - t)))

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        self._stop.set()
        self._thread.join()
        self.peak = max(self.peak, self._rss())
        return False


def max_rss_bytes() -> int:
    """Peak resident memory of the whole process so far (getrusage), bytes."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def table(rows, headers):
    """Format rows as a Markdown table."""
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(headers)]
    line = lambda cells: "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths)) + " |"
    out = [line(headers), "|" + "|".join("-" * (w + 2) for w in widths) + "|"]
    out += [line(r) for r in rows]
    return "\n".join(out)
