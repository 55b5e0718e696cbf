"""Where a study runs: local processes (default), a Dask cluster, or a local Dask cluster.

:func:`study_executor` yields a :class:`StudyExecutor`: what :func:`run_study
<airship_casadi.studies.run.run_study>` and :func:`~airship_casadi.parallel.run_unordered` take
as ``executor`` and ``workers``, and a description for messages.

* ``study_executor(workers=N)`` — ``N`` local worker processes (default every core), no extra
  dependency and no network port; a pool that loses a worker is rebuilt.
* ``study_executor(scheduler="tcp://host:8786")`` — the workers of a running Dask scheduler
  (``distributed.Client(address).get_executor()``); the scheduler reruns the tasks of a worker
  it loses. ``tls://host:8786`` with ``tls={"ca_file": …, "cert": …, "key": …}`` (PEM files)
  connects over TLS with a client certificate (``distributed.security.Security``).
* ``study_executor(local_cluster=N)`` — a ``distributed.LocalCluster`` of ``N`` worker processes
  (one thread each) on this machine, started and stopped here: the Dask path without a cluster.
  It listens on the loopback interface only, its HTTP server on a random port (never 8787).

**Bounded waits.** Nothing here waits longer than a bound the caller sets: before
``distributed.Client`` is made, the scheduler's address is probed with a plain socket within
``connect_timeout`` — a Dask scheduler greets a new connection first, so a port that stays
silent (another service, a firewall) or answers with something else (an HTTP server) is refused
with a message saying so, instead of waiting inside the client or reading an HTTP reply as a
frame length. The first worker is awaited at most ``worker_timeout``; then every worker is asked
(with stdlib code only, so that it runs even where the package is missing) whether it can import
the modules a study needs (:data:`WORKER_MODULES`), within ``connect_timeout``.

**Who can run code.** A Dask scheduler runs whatever its clients send, on every worker: anyone
who can connect to its port can run code as the workers' user. Plain ``tcp://`` has neither
encryption nor authentication; between machines, use ``tls://`` with certificates (the
scheduler and workers started with ``--tls-ca-file``, ``--tls-cert``, ``--tls-key`` and the
client given the same CA), or keep the port inside a private network or an SSH tunnel.

Dask is the optional extra ``pip install "airship_casadi[dask]"``, imported only here and only
when asked for.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
import os
import socket
import struct
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .. import interrupts
from ..errors import InputError
from ..parallel import ExecutorLike, process_pool

__all__ = [
    "StudyExecutor",
    "study_executor",
    "import_distributed",
    "probe_scheduler",
    "children",
    "reap_children",
    "local_pool",
    "DASK_EXTRA",
    "WAIT_FOR_WORKERS",
    "CONNECT_TIMEOUT",
    "WORKER_MODULES",
    "TLS_FILES",
]

DASK_EXTRA = 'pip install "airship_casadi[dask]"'
#: Default wait for a Dask scheduler's first worker (s).
WAIT_FOR_WORKERS = 60.0
#: Default bound of connecting to a Dask scheduler and of asking its workers (s).
CONNECT_TIMEOUT = 20.0
#: The modules a worker must import to run a study's cases.
WORKER_MODULES = ("airship_casadi", "casadi", "numpy", "scipy")
#: The keys of a ``tls`` table: PEM files of the certificate authority, and the client's own
#: certificate and private key.
TLS_FILES = ("ca_file", "cert", "key")
#: The largest header a Dask handshake starts with (bytes); larger is not Dask.
_MAX_HANDSHAKE = 1 << 20
#: How long a stopped local worker process gets to exit before it is killed (s).
_REAP_TIMEOUT = 2.0


@dataclass(frozen=True)
class StudyExecutor:
    """An executor for a study and what it has.

    Parameters
    ----------
    executor : None, Executor or callable
        As :func:`~airship_casadi.parallel.run_unordered` takes it (None: local processes).
    workers : int
        Worker processes (or Dask worker threads) it runs on.
    description : str
        One line for messages, e.g. ``"2 local processes"``.
    """

    executor: ExecutorLike
    workers: int
    description: str


def import_distributed():
    """The ``distributed`` package, or an :class:`~airship_casadi.errors.InputError` saying how to
    install it."""
    try:
        import distributed
    except ImportError:
        raise InputError(
            f"the Dask executor needs dask.distributed, which is not installed: {DASK_EXTRA}"
        ) from None
    return distributed


def reap_children(before: set[int], timeout: float = _REAP_TIMEOUT) -> None:
    """End the ``multiprocessing`` children of this process that were not running when
    ``before`` (their pids) was taken: terminated, given ``timeout`` s, then killed.

    A pool interrupted while it starts can leave a worker the pool does not know of yet,
    blocked on its pipe; Python's exit would wait for it forever. Called when a study ends.

    Parameters
    ----------
    before : set of int
        Pids of the children that are not this study's.
    timeout : float
        Seconds each child gets to exit after SIGTERM.
    """
    mine = [p for p in multiprocessing.active_children() if p.pid not in before]
    for proc in mine:
        proc.terminate()
    deadline = time.monotonic() + timeout
    for proc in mine:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()
            proc.join(timeout)


def local_pool(workers: int) -> cf.Executor:
    """A pool of ``workers`` local processes (:func:`~airship_casadi.parallel.process_pool`)
    whose ``submit`` — where the pool forks its workers — is a block Ctrl-C does not cut in two
    (:func:`airship_casadi.interrupts.deferred`): an interrupt raised between a fork and the
    pool's bookkeeping would leave a worker the pool does not know of, blocked on its pipe, and
    Python's exit waiting for it.

    Parameters
    ----------
    workers : int
        Number of processes.

    Returns
    -------
    concurrent.futures.ProcessPoolExecutor
    """
    pool = process_pool(workers)
    submit = pool.submit

    def deferred_submit(*args, **kwargs):
        with interrupts.deferred():
            return submit(*args, **kwargs)

    pool.submit = deferred_submit  # type: ignore[method-assign]
    return pool


def children() -> set[int]:
    """Pids of this process's running ``multiprocessing`` children (for :func:`reap_children`)."""
    return {p.pid for p in multiprocessing.active_children() if p.pid is not None}


def _positive(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise InputError(f"{name} must be a positive number of seconds, got {value!r}")
    return float(value)


def _host_port(address: str) -> tuple[str, str, int]:
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    host, colon, port = rest.rpartition(":")
    if scheme not in ("tcp", "tls") or not colon or not host or not port.isdigit():
        raise InputError(
            f"scheduler must be an address tcp://host:port or tls://host:port, got {address!r}"
        )
    return scheme, host.strip("[]"), int(port)


def probe_scheduler(address: str, timeout: float, ssl_context: Any = None) -> None:
    """Check within ``timeout`` s that a Dask scheduler answers at ``address``; an
    :class:`~airship_casadi.errors.InputError` saying what is there instead (nothing, a silent
    service, another protocol).

    A Dask scheduler sends its handshake as soon as a connection opens: an 8-byte little-endian
    length, then that many bytes. Nothing is sent to the peer.

    Parameters
    ----------
    address : str
        ``tcp://host:port`` or ``tls://host:port``.
    timeout : float
        The bound of the whole check (s).
    ssl_context : ssl.SSLContext, optional
        For ``tls://``: the client's context (certificates).
    """
    scheme, host, port = _host_port(address)
    where = f"the Dask scheduler at {address}"
    deadline = time.monotonic() + timeout
    try:
        sock = socket.create_connection((host, port), timeout=timeout)
    except TimeoutError:
        raise InputError(
            f"{where}: no answer within {timeout:g} s (is the host up, is a firewall dropping "
            "the connection?)"
        ) from None
    except OSError as exc:
        raise InputError(f"cannot reach {where}: {exc.strerror or exc}") from None
    with contextlib.ExitStack() as stack:
        stack.enter_context(sock)
        if scheme == "tls":
            try:
                sock = stack.enter_context(
                    ssl_context.wrap_socket(
                        sock, server_hostname=host if ssl_context.check_hostname else None
                    )
                )
            except (OSError, ValueError) as exc:
                raise InputError(f"{where}: the TLS handshake failed: {exc}") from None
        head = b""
        try:
            while len(head) < 8:
                sock.settimeout(max(1e-3, deadline - time.monotonic()))
                data = sock.recv(8 - len(head))
                if not data:
                    break
                head += data
        except TimeoutError:
            raise InputError(
                f"{where}: the port accepts connections but sent no Dask handshake within "
                f"{timeout:g} s; another service holds it (a Dask scheduler greets first)"
            ) from None
        except OSError as exc:
            raise InputError(f"{where}: the connection failed: {exc}") from None
    if len(head) < 8:
        raise InputError(f"{where}: the peer closed the connection without a Dask handshake")
    size = struct.unpack("<Q", head)[0]
    if not 8 <= size <= _MAX_HANDSHAKE:
        raise InputError(
            f"{where}: the peer answers, but not as a Dask scheduler (it sent {head!r}); "
            "another service holds the port"
        )


def _security(distributed, tls: Mapping | None):
    """The ``distributed.security.Security`` of the ``tls`` table (PEM files), or None."""
    if tls is None:
        return None
    if not isinstance(tls, Mapping) or set(tls) != set(TLS_FILES):
        raise InputError(f"tls must name the PEM files {list(TLS_FILES)}, got {tls!r}")
    for key in TLS_FILES:
        if not isinstance(tls[key], (str, os.PathLike)) or not Path(tls[key]).is_file():
            raise InputError(f"tls.{key}: no such file: {tls[key]!r}")
    return distributed.security.Security(
        tls_ca_file=str(tls["ca_file"]),
        tls_client_cert=str(tls["cert"]),
        tls_client_key=str(tls["key"]),
        require_encryption=True,
    )


def _check_workers(client, where: str, timeout: float) -> None:
    """Ask every worker, within ``timeout`` s, whether it can import :data:`WORKER_MODULES`
    (with ``eval`` of stdlib code, which runs even where the package is missing)."""
    find = "__import__('importlib.util').util.find_spec"
    expr = f"[m for m in {WORKER_MODULES!r} if {find}(m) is None]"
    workers = list(client.nthreads())
    futures = [
        client.submit(eval, expr, workers=[w], allow_other_workers=False, pure=False)
        for w in workers
    ]
    deadline = time.monotonic() + timeout
    for w, fut in zip(workers, futures):
        try:
            missing = fut.result(timeout=max(1e-3, deadline - time.monotonic()))
        except TimeoutError:
            raise InputError(
                f"{where}: the worker {w} did not answer a trivial task within {timeout:g} s"
            ) from None
        if missing:
            raise InputError(
                f"{where}: the worker {w} cannot import {', '.join(missing)} "
                f"(ModuleNotFoundError); install the package on every worker: {DASK_EXTRA}"
            )


@contextlib.contextmanager
def study_executor(
    workers: int | None = None,
    scheduler: str | None = None,
    local_cluster: int | None = None,
    *,
    tls: Mapping | None = None,
    connect_timeout: float | None = None,
    worker_timeout: float | None = None,
    dashboard: bool = False,
) -> Iterator[StudyExecutor]:
    """The executor of a study (module docstring); a Dask client or cluster started here is
    closed on leaving, and local worker processes left running are ended.

    Parameters
    ----------
    workers : int, optional
        Local worker processes (default every core); not with a Dask option.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786`` or ``tls://host:8786``).
    local_cluster : int, optional
        Start a local Dask cluster of this many worker processes.
    tls : mapping, optional
        ``{"ca_file", "cert", "key"}``: PEM files for a ``tls://`` scheduler.
    connect_timeout : float, optional
        Bound of reaching the scheduler and of asking its workers (s; default
        :data:`CONNECT_TIMEOUT`).
    worker_timeout : float, optional
        Longest wait for the scheduler's first worker (s; default :data:`WAIT_FOR_WORKERS`).
    dashboard : bool
        Serve the local cluster's dashboard (on the loopback interface, a random port; the link
        is in the description).

    Yields
    ------
    StudyExecutor

    Examples
    --------
    >>> with study_executor(workers=1) as ex:
    ...     ex.description
    '1 local process'
    """
    chosen = [n for n, v in (("workers", workers), ("scheduler", scheduler)) if v is not None]
    chosen += ["local_cluster"] if local_cluster is not None else []
    if len(chosen) > 1:
        raise InputError(f"give one of workers, scheduler and local_cluster, got {chosen}")
    for name, n in (("workers", workers), ("local_cluster", local_cluster)):
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
            raise InputError(f"{name} must be a positive integer, got {n!r}")
    connect_timeout = _positive(
        "connect_timeout", CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
    )
    worker_timeout = _positive(
        "worker_timeout", WAIT_FOR_WORKERS if worker_timeout is None else worker_timeout
    )
    if tls is not None and scheduler is None:
        raise InputError("tls applies to a tls:// scheduler only")
    before = children()
    try:
        if scheduler is None and local_cluster is None:
            n = workers or os.cpu_count() or 1
            yield StudyExecutor(None, n, f"{n} local process{'es' if n > 1 else ''}")
            return
        distributed = import_distributed()
        with contextlib.ExitStack() as stack:
            if local_cluster is not None:
                cluster = stack.enter_context(
                    distributed.LocalCluster(
                        n_workers=local_cluster,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address="127.0.0.1:0",
                        worker_dashboard_address="127.0.0.1:0",
                        scheduler_kwargs={"dashboard": dashboard},
                        silence_logs=logging.ERROR,
                    )
                )
                client = stack.enter_context(distributed.Client(cluster))
                where = f"a local Dask cluster of {local_cluster} worker processes"
                if dashboard:
                    where += f", dashboard {cluster.dashboard_link}"
            else:
                client = stack.enter_context(_client(distributed, scheduler, tls, connect_timeout))
                where = f"the Dask scheduler at {scheduler}"
            try:
                client.wait_for_workers(1, timeout=worker_timeout)
            except TimeoutError:
                raise InputError(
                    f"{where} has had no worker for {worker_timeout:g} s (start workers, or "
                    "wait longer: --worker-timeout)"
                ) from None
            _check_workers(client, where, connect_timeout)
            threads = sum(client.nthreads().values())
            yield StudyExecutor(
                client.get_executor(), threads, f"{where} ({threads} worker threads)"
            )
    finally:
        reap_children(before)


@contextlib.contextmanager
def _client(distributed, scheduler: Any, tls: Mapping | None, timeout: float):
    """A ``distributed.Client`` of the scheduler at ``scheduler``, probed first (module
    docstring)."""
    if not isinstance(scheduler, str) or not scheduler:
        raise InputError(f"scheduler must be an address such as tcp://host:8786, got {scheduler!r}")
    scheme, _, _ = _host_port(scheduler)
    security = _security(distributed, tls)
    if scheme == "tls" and security is None:
        raise InputError(
            f"{scheduler} is a TLS address: give the certificate files (--tls-ca-file, "
            "--tls-cert, --tls-key; tls = {ca_file, cert, key})"
        )
    if scheme == "tcp" and security is not None:
        raise InputError(f"TLS files were given for the plain-TCP address {scheduler}: use tls://")
    context = security.get_connection_args("client")["ssl_context"] if security else None
    probe_scheduler(scheduler, timeout, context)
    try:
        client = distributed.Client(
            scheduler, timeout=f"{timeout}s", security=security, set_as_default=False
        )
    except (OSError, ValueError) as exc:  # it went away since the probe, or refused us
        raise InputError(f"cannot connect to the Dask scheduler at {scheduler}: {exc}") from None
    with client:
        yield client
