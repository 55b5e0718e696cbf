"""Where a study runs, with every wait bounded: a port held by another service, an HTTP server,
a TLS address without certificates, workers that cannot import the package, no workers, a local
cluster's ports, and local workers left by an interrupted pool start. Loopback only."""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import shutil
import socket
import subprocess
import threading
import time
from collections.abc import Iterator

import pytest

from airship_casadi.errors import InputError
from airship_casadi.studies import executors, study_executor
from airship_casadi.studies.executors import probe_scheduler, reap_children


@contextlib.contextmanager
def loopback_server(reply: bytes | None, greet: bytes | None = None) -> Iterator[str]:
    """A TCP server on a free loopback port that accepts and then sends ``greet`` at once (if
    given) and ``reply`` to whatever it receives (if given); otherwise says nothing."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(16)
    srv.settimeout(0.2)
    stop = threading.Event()
    conns: list[socket.socket] = []

    def serve():
        while not stop.is_set():
            try:
                conn, _ = srv.accept()
            except OSError:
                continue
            conns.append(conn)
            if greet:
                conn.sendall(greet)
            if reply:
                conn.settimeout(5)
                with contextlib.suppress(OSError):
                    if conn.recv(65536):
                        conn.sendall(reply)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{srv.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(5)
        for c in conns:
            c.close()
        srv.close()


def enter(**options) -> None:
    """Open and close the executor of ``options``."""
    with study_executor(**options):
        pass


HTTP = b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n"


def test_a_silent_service_on_the_port_is_refused_within_the_timeout():
    with loopback_server(None) as address:
        t0 = time.monotonic()
        with pytest.raises(
            InputError,
            match=r"accepts connections but sent no Dask handshake "
            r"within 1 s; another service holds it",
        ):
            enter(scheduler=address, connect_timeout=1.0)
        assert time.monotonic() - t0 < 5


def test_an_http_server_is_refused_without_reading_its_reply_as_a_frame():
    # one that answers only once spoken to is silent to the probe
    with loopback_server(HTTP) as address, pytest.raises(InputError, match="no Dask handshake"):
        probe_scheduler(address, 1.0)
    # a service that speaks first
    with (
        loopback_server(None, greet=HTTP) as address,
        pytest.raises(
            InputError, match=r"answers, but not as a Dask scheduler \(it sent b'HTTP/1\.1'\)"
        ),
    ):
        probe_scheduler(address, 1.0)


def test_nothing_listening_and_bad_addresses_are_one_line():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed
    with pytest.raises(InputError, match=r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1"):
        probe_scheduler(f"tcp://127.0.0.1:{port}", 1.0)
    for bad in ("http://127.0.0.1:80", "tcp://127.0.0.1", "127.0.0.1:x"):
        with pytest.raises(InputError, match="scheduler must be an address tcp://host:port"):
            enter(scheduler=bad)
    with pytest.raises(InputError, match="connect_timeout must be a positive number"):
        enter(scheduler="tcp://127.0.0.1:1", connect_timeout=0)


def test_tls_needs_its_files_and_builds_a_security_object(tmp_path):
    pytest.importorskip("distributed")
    with pytest.raises(
        InputError,
        match=r"is a TLS address: give the certificate files "
        r"\(--tls-ca-file, --tls-cert, --tls-key",
    ):
        enter(scheduler="tls://127.0.0.1:8786")
    with pytest.raises(InputError, match=r"tls\.ca_file: no such file"):
        enter(
            scheduler="tls://127.0.0.1:8786",
            tls={"ca_file": tmp_path / "ca.pem", "cert": tmp_path / "c", "key": tmp_path / "k"},
        )
    import distributed

    for name in ("ca.pem", "c.pem", "k.pem"):
        (tmp_path / name).write_text("")
    files = {"ca_file": tmp_path / "ca.pem", "cert": tmp_path / "c.pem", "key": tmp_path / "k.pem"}
    security = executors._security(distributed, files)
    assert security.require_encryption and security.tls_ca_file == str(files["ca_file"])
    assert security.tls_client_cert == str(files["cert"])
    with pytest.raises(InputError, match="TLS files were given for the plain-TCP address"):
        enter(scheduler="tcp://127.0.0.1:8786", tls=files)


@pytest.fixture(scope="module")
def scheduler_without_workers():
    """A Dask scheduler on loopback with no worker (in this process)."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=0,
        processes=False,
        protocol="tcp",
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    ) as cluster:
        yield cluster


def test_no_worker_is_a_bounded_wait_the_user_sets(scheduler_without_workers):
    t0 = time.monotonic()
    with pytest.raises(
        InputError,
        match=r"has had no worker for 1 s \(start workers, or wait "
        r"longer: --worker-timeout\)",
    ):
        enter(scheduler=scheduler_without_workers.scheduler_address, worker_timeout=1.0)
    assert time.monotonic() - t0 < 10


def test_a_worker_that_cannot_import_the_package_is_named(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executors, "WORKER_MODULES", ("numpy", "no_such_module_for_this_test"))
    with pytest.raises(
        InputError,
        match=r"the worker tcp://127\.0\.0\.1:\d+ cannot import "
        r"no_such_module_for_this_test \(ModuleNotFoundError\); install",
    ):
        enter(local_cluster=1)


def _blocked_on_a_pipe(conn) -> None:
    conn.recv()  # as a pool worker waiting for its first task


def test_local_workers_left_running_are_ended_in_bounded_time():
    before = executors.children()
    ctx = multiprocessing.get_context("fork")
    _, b = ctx.Pipe()
    procs = [ctx.Process(target=_blocked_on_a_pipe, args=(b,)) for _ in range(2)]
    for p in procs:
        p.start()
    t0 = time.monotonic()
    reap_children(before, timeout=2.0)
    assert time.monotonic() - t0 < 6
    assert not any(p.is_alive() for p in procs)
    assert executors.children() <= before  # only those from before (the session's Dask cluster)


def _certificates(folder) -> dict:
    """A CA and one certificate it signed (for 127.0.0.1), made with the openssl command."""
    run = functools.partial(subprocess.run, check=True, capture_output=True, cwd=folder)
    run(
        [
            "openssl",
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-days",
            "1",
            "-subj",
            "/CN=test-ca",
            "-keyout",
            "ca.key",
            "-out",
            "ca.pem",
        ]
    )
    run(
        [
            "openssl",
            "req",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-subj",
            "/CN=127.0.0.1",
            "-keyout",
            "node.key",
            "-out",
            "node.csr",
        ]
    )
    (folder / "san.cnf").write_text("subjectAltName=IP:127.0.0.1\n")
    run(
        [
            "openssl",
            "x509",
            "-req",
            "-in",
            "node.csr",
            "-CA",
            "ca.pem",
            "-CAkey",
            "ca.key",
            "-CAcreateserial",
            "-days",
            "1",
            "-extfile",
            "san.cnf",
            "-out",
            "node.pem",
        ]
    )
    return {"ca_file": folder / "ca.pem", "cert": folder / "node.pem", "key": folder / "node.key"}


@pytest.mark.skipif(shutil.which("openssl") is None, reason="needs the openssl command")
def test_a_tls_scheduler_is_reached_with_certificates_and_refused_without(tmp_path):
    distributed = pytest.importorskip("distributed")
    files = _certificates(tmp_path)
    security = executors._security(distributed, files)
    security.tls_scheduler_cert, security.tls_scheduler_key = str(files["cert"]), str(files["key"])
    security.tls_worker_cert, security.tls_worker_key = str(files["cert"]), str(files["key"])
    with distributed.LocalCluster(
        n_workers=1,
        threads_per_worker=1,
        processes=False,
        protocol="tls",
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
        security=security,
    ) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tls://127.0.0.1:")
        with study_executor(scheduler=address, tls=files, connect_timeout=10.0) as ex:
            assert ex.workers == 1 and f"the Dask scheduler at {address}" in ex.description
            assert ex.executor.submit(abs, -3).result(timeout=30) == 3
        with pytest.raises(InputError, match="is a TLS address: give the certificate files"):
            enter(scheduler=address)
        # the TLS port spoken to in plain TCP: the probe is refused, nothing hangs
        t0 = time.monotonic()
        with pytest.raises(InputError, match=r"Dask handshake|not as a Dask scheduler|closed"):
            probe_scheduler(address.replace("tls://", "tcp://"), 2.0)
        assert time.monotonic() - t0 < 6
