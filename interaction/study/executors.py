"""Where the speeds of a sweep run: in this process, in local worker processes, or on Dask.

Every executor calls the same function per speed with the same arguments, so the maxima are
identical whichever runs them (tested). Each reports a finished speed through ``done(i,
result)`` as soon as it completes, which saves it: an interrupted or failed sweep keeps every
speed finished before.
"""

from __future__ import annotations

import concurrent.futures as cf
import pickle

from fem.processes import die_with_parent

__all__ = ["SchedulerUnreachableError", "SweepRunError", "run_serial", "run_pool", "open_pool",
           "run_dask", "connect"]


class SchedulerUnreachableError(ConnectionError, ValueError):
    """The Dask scheduler given by address could not be reached."""


class SweepRunError(RuntimeError):
    """A speed of the sweep failed; the speeds finished before it are saved."""


def _failed(speed, exc, where=""):
    return SweepRunError(f"speed {speed * 3.6:.2f} km/h failed{where}: "
                         f"{type(exc).__name__}: {exc}")


def run_serial(fn, bridge, train, todo, args, done, speeds):
    """Run ``fn(bridge, train, *args(i))`` for each ``i`` in ``todo`` here, in order.

    Parameters
    ----------
    fn : callable(bridge, train, *args) -> result
        The unit of work (:func:`interaction.study.sweep.run_speed`).
    bridge, train : object
        Passed to every call (a ModalBridge and a Train in a sweep).
    todo : sequence of int
        Indices of the speeds to run.
    args : callable(int) -> tuple
        The remaining arguments of speed ``i``.
    done : callable(int, result)
        Called with each result as soon as it is computed (the sweep saves it there).
    speeds : array_like, shape (n_speeds,)
        The sweep's speeds, m/s; they name a failed speed in the error.

    Raises
    ------
    SweepRunError
        ``fn`` raised; every speed finished before has been passed to ``done``.

    Examples
    --------
    >>> out = {}
    >>> run_serial(max, 1, 2, [0, 1], lambda i: (3 * i,), out.__setitem__, [10.0, 20.0])
    >>> out
    {0: 2, 1: 3}
    >>> run_serial(divmod, 1, 0, [0], lambda i: (), out.__setitem__, [10.0])
    Traceback (most recent call last):
    ...
    interaction.study.executors.SweepRunError: speed 36.00 km/h failed: ZeroDivisionError: ...
    """
    for i in todo:
        try:
            r = fn(bridge, train, *args(i))
        except Exception as e:
            raise _failed(speeds[i], e) from e
        done(i, r)


# Per worker process: the bridge and train sent once by the pool initializer, so that they are
# not pickled per speed and the bridge's spline cache is built once per worker. Filled only in
# worker processes, at run time.
_WORKER_STATE = {}


def _init_worker(payload, fn):
    die_with_parent()
    _WORKER_STATE["bridge"], _WORKER_STATE["train"] = pickle.loads(payload)
    _WORKER_STATE["fn"] = fn


def _in_worker(*a):
    return _WORKER_STATE["fn"](_WORKER_STATE["bridge"], _WORKER_STATE["train"], *a)


def run_pool(workers, fn, bridge, train, todo, args, done, speeds, pool=None):
    """Run the speeds on ``workers`` local processes (``concurrent.futures``).

    The bridge and train are pickled once and unpickled once per worker (pool initializer);
    results arrive in order of completion. On a failure or an interrupt the speeds not yet
    started are cancelled.

    Parameters
    ----------
    workers : int
        Processes (at most ``len(todo)`` are started).
    fn, bridge, train, todo, args, done, speeds
        As :func:`run_serial`; ``fn`` and the values ``args`` returns must be picklable.
    pool : concurrent.futures.ProcessPoolExecutor, optional
        A pool of :func:`open_pool` with the same ``fn``, bridge and train, kept across calls
        (its workers already hold them); ``workers`` is then not read.

    Raises
    ------
    SweepRunError
        A speed failed in a worker; the speeds finished before have been passed to ``done``.

    Examples
    --------
    >>> out = {}
    >>> run_pool(2, max, 1, 2, [0, 1, 2], lambda i: (2 * i,), out.__setitem__, [10.0] * 3)
    >>> sorted(out.items())
    [(0, 2), (1, 2), (2, 4)]
    """
    if pool is not None:
        _run_on(pool, todo, args, done, speeds)
        return
    with open_pool(min(workers, len(todo)), fn, bridge, train) as ex:
        _run_on(ex, todo, args, done, speeds)


def open_pool(workers, fn, bridge, train):
    """A process pool whose ``workers`` processes each hold ``bridge`` and ``train`` (pickled
    once, unpickled once per worker) for :func:`run_pool` calls of ``fn``: a run of several
    rounds (the assessment's peak refinement) starts its workers, and builds their caches,
    once.

    Examples
    --------
    >>> out = {}
    >>> with open_pool(2, max, 1, 2) as pool:
    ...     for r in range(2):
    ...         run_pool(2, max, 1, 2, [0, 1], lambda i: (3 * i + r,), out.__setitem__,
    ...                  [10.0] * 2, pool=pool)
    >>> sorted(out.items())
    [(0, 2), (1, 4)]
    """
    payload = pickle.dumps((bridge, train), protocol=pickle.HIGHEST_PROTOCOL)
    ex = cf.ProcessPoolExecutor(max_workers=max(1, int(workers)), initializer=_init_worker,
                                initargs=(payload, fn))
    # the workers are forked now, before the caller starts a thread of its own: a fork while
    # another thread is inside a multithreaded BLAS call left that call spinning for good
    # (seen with the assessment's LM71 thread; the first submit forks every worker)
    ex.submit(_ready).result()
    return ex


def _ready():
    """Nothing: run once in a new pool to start its workers."""


def _run_on(ex, todo, args, done, speeds):
    """Submit ``todo`` to the pool ``ex``; each result to ``done`` as it completes."""
    futs = {ex.submit(_in_worker, *args(i)): i for i in todo}
    try:
        for f in cf.as_completed(futs):
            i = futs[f]
            try:
                r = f.result()
            except Exception as e:
                raise _failed(speeds[i], e) from e
            done(i, r)
    except BaseException:
        for f in futs:
            f.cancel()
        raise


def connect(scheduler, timeout):
    """A ``dask.distributed.Client`` of the scheduler at ``scheduler`` (address), or an error.

    Parameters
    ----------
    scheduler : str
        Scheduler address, e.g. ``"tcp://10.0.0.5:8786"``.
    timeout : float
        Seconds to wait for the connection.

    Returns
    -------
    dask.distributed.Client
        Not set as the default client; the caller closes it.

    Raises
    ------
    ValueError
        ``dask.distributed`` is not installed (the ``dask`` extra).
    SchedulerUnreachableError
        No scheduler answers at ``scheduler`` within ``timeout``.

    Examples
    --------
    >>> connect("tcp://127.0.0.1:9", 0.2)
    Traceback (most recent call last):
    ...
    interaction.study.executors.SchedulerUnreachableError: cannot reach the Dask scheduler at 'tcp://127.0.0.1:9' within 0.2 s (...); results already saved are kept
    """
    try:
        from dask.distributed import Client
    except ImportError as e:  # the optional extra
        raise ValueError("scheduler given but dask.distributed is not installed "
                         "(pip install 'trainbridge[dask]')") from e
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise SchedulerUnreachableError(
            f"cannot reach the Dask scheduler at {scheduler!r} within {timeout} s ({e}); "
            "results already saved are kept") from None


def run_dask(client, fn, bridge, train, todo, args, done, speeds):
    """Run the speeds on a Dask cluster (bridge and train scattered once).

    Parameters
    ----------
    client : dask.distributed.Client
        See :func:`connect`.
    fn, bridge, train, todo, args, done, speeds
        As :func:`run_serial`; ``fn`` runs on the workers (``pure=False``: never deduplicated).

    Raises
    ------
    SweepRunError
        A speed failed on the cluster; the speeds finished before have been passed to
        ``done``, the others are cancelled.

    Examples
    --------
    >>> from dask.distributed import Client
    >>> client = Client(processes=False, n_workers=1, dashboard_address=None)
    >>> out = {}
    >>> run_dask(client, max, 1, 2, [0, 1, 2], lambda i: (2 * i,), out.__setitem__, [10.0] * 3)
    >>> client.close()
    >>> sorted(out.items())
    [(0, 2), (1, 2), (2, 4)]
    """
    from dask.distributed import as_completed

    b_f = client.scatter(bridge, broadcast=True)
    t_f = client.scatter(train, broadcast=True)
    futs = {client.submit(fn, b_f, t_f, *args(i), pure=False): i for i in todo}
    try:
        for f in as_completed(list(futs), loop=client.loop):
            i = futs[f]
            try:
                r = f.result()
            except Exception as e:
                raise _failed(speeds[i], e, " on the cluster") from e
            done(i, r)
    except BaseException:
        client.cancel(list(futs))
        raise
