"""Ctrl-C is always obeyed: exit 130 within 2 s, one line, no traceback, outputs never replaced.

The commands run as child processes with ``AIRSHIP_CASADI_READY_LINES=1``: they say on stderr when
their SIGINT handler is in place (``ready: start``) and when they put an output in place
(``ready: commit PATH``), so the tests send their signals relative to that line instead of
sleeping and guessing. Every child has a hard timeout and is killed in any case; its output goes
through a size cap. The outputs of an interrupted run are the old ones, untouched (prepared
here), unless the run had committed them — then they are the complete new ones; nothing is left
beside them.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import contextlib
import os
import random
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from airship_casadi import interrupts
from airship_casadi.errors import InputError
from airship_casadi.outputs import OutputFolder, atomic_file, atomic_files, read_manifest

ROOT = Path(__file__).resolve().parents[2]
READY = "airship-casadi: ready: "
#: Hard limit of any child (s) and of what it may print (bytes).
CHILD_TIMEOUT, OUTPUT_CAP = 40.0, 5_000_000
#: The exit after SIGINT must come within this (s).
EXIT_WITHIN = 2.0
#: Words that must never appear on stderr of an interrupted command.
FORBIDDEN = ("Traceback", "Fatal Python", "KeyboardInterrupt", "Error", "error:", "WARNING")

pytestmark = pytest.mark.skipif(os.name != "posix", reason="POSIX signals")


# ----------------------------------------------------------------------------- a child process
@dataclass
class Child:
    """A CLI child with stderr lines timestamped as they arrive and stdout counted (capped)."""

    argv: list[str]
    cwd: Path
    preexec: object = None
    lines: list[tuple[float, str]] = field(default_factory=list)
    out_bytes: int = 0

    def _start(self):
        """In the child before it runs: SIGINT handled as at a terminal (a parent that ignores
        it, e.g. a shell running this suite in the background, would pass SIG_IGN on, and the
        command rightly leaves an ignored SIGINT ignored), then the test's own ``preexec``."""
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if self.preexec is not None:
            self.preexec()

    def __post_init__(self):
        env = dict(os.environ, AIRSHIP_CASADI_READY_LINES="1", PYTHONPATH=str(ROOT))
        self.t0 = time.monotonic()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "airship_casadi", *self.argv],
            cwd=self.cwd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            preexec_fn=self._start,
        )
        self._readers = [
            threading.Thread(target=self._read_err, daemon=True),
            threading.Thread(target=self._read_out, daemon=True),
        ]
        for t in self._readers:
            t.start()

    def _read_err(self):
        for raw in self.proc.stderr:
            self.lines.append((time.monotonic(), raw.decode(errors="replace").rstrip("\n")))
            if sum(len(s) for _, s in self.lines) > OUTPUT_CAP:
                self.proc.kill()

    def _read_out(self):
        while chunk := self.proc.stdout.read(65536):
            self.out_bytes += len(chunk)
            if self.out_bytes > OUTPUT_CAP:
                self.proc.kill()

    def wait_line(self, prefix: str, timeout: float = CHILD_TIMEOUT) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(s.startswith(prefix) for _, s in self.lines):
                return True
            if self.proc.poll() is not None:
                return any(s.startswith(prefix) for _, s in self.lines)
            time.sleep(0.005)
        return False

    def interrupt_and_wait(self) -> float | None:
        """SIGINT now (if still running); returns the seconds to its exit, None if it had
        finished before."""
        if self.proc.poll() is not None:
            return None
        sent = time.monotonic()
        self.proc.send_signal(signal.SIGINT)
        self.proc.wait(timeout=CHILD_TIMEOUT)
        return time.monotonic() - sent

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(timeout=10)
        for t in self._readers:
            t.join(timeout=5)

    @property
    def text(self) -> list[str]:
        return [s for _, s in self.lines if not s.startswith(READY)]

    def committed(self, target: Path) -> bool:
        return any(
            s.startswith(READY + "commit ") and str(target) in s.split()[3:] for _, s in self.lines
        )


# ----------------------------------------------------------------------------- the commands
def _old_folder(path: Path) -> dict:
    with OutputFolder(path, command="old") as out:
        (out / "old.txt").write_text("the old set\n")
    return read_manifest(path)


MODES_SPEC = 'job = "modes"\n[grid]\n"tank.x" = {start = -0.9, stop = 0.9, num = 40}\n'

THRUST_CASES = ("Normal", "No_burn", "Aft_tank")


def _command(name: str, tmp: Path):
    """(argv, outputs: list of (path, kind), leftovers allowed) of the command ``name``, with
    old outputs prepared in ``tmp``."""
    if name == "figures":
        return ["figures", "--out", str(tmp / "figs"), "--dt", "20"], [tmp / "figs"], ()
    if name == "simulate":
        return (
            ["simulate", "--duration", "5000", "--dt", "0.05", "--out", str(tmp / "run.csv")],
            [tmp / "run.csv"],
            (),
        )
    if name == "simulate-scenario":
        return (
            ["simulate", "--scenario", "thrust", "--dt", "0.02", "--out", str(tmp / "s.csv")],
            [tmp / f"s_{case}.csv" for case in THRUST_CASES],
            (),
        )
    if name == "ocp":
        return ["ocp", "cruise", "--out", str(tmp / "plan")], [tmp / "plan"], ()
    if name == "control":
        return ["control", "fixed-lqr", "--out", str(tmp / "ctl")], [tmp / "ctl"], ()
    if name == "compare":
        argv = ["control", "compare", "--seeds", "1", "--duration", "1500", "--workers", "2"]
        return [*argv, "--out", str(tmp / "cmp")], [tmp / "cmp"], ()
    if name == "study":
        (tmp / "map.toml").write_text(MODES_SPEC)
        argv = ["study", "map.toml", "--out", str(tmp / "map"), "--workers", "2", "--chunk", "1"]
        return argv, [tmp / "map"], ("map.toml", "map.partial")
    if name == "trim-sweep":
        return ["trim", "--sweep", "4000", "--T-main", "20"], [], ()
    raise ValueError(name)


COMMANDS = (
    "figures",
    "simulate",
    "simulate-scenario",
    "ocp",
    "control",
    "compare",
    "study",
    "trim-sweep",
)


def _prepare(outputs: list[Path]) -> dict:
    old = {}
    for path in outputs:
        if path.suffix:
            path.write_text(f"old {path.name}\n")
            old[path] = path.read_bytes()
        else:
            old[path] = _old_folder(path)
    return old


def _interrupt_once(name: str, tmp: Path, delay: float, load: bool = False) -> tuple[str, float]:
    """Run ``name`` in ``tmp``, SIGINT ``delay`` s after its ready line; check everything; return
    what happened (``"interrupted"``, ``"committed"`` or ``"finished"``) and the seconds from the
    signal to the exit."""
    tmp.mkdir(parents=True, exist_ok=True)
    argv, outputs, allowed = _command(name, tmp)
    old = _prepare(outputs)
    burner = (
        subprocess.Popen([sys.executable, "-c", "while True: pass"]) if load else None
    )  # CPU load beside the command
    child = Child(argv, tmp)
    try:
        assert child.wait_line(READY + "start"), child.text
        time.sleep(delay)
        took = child.interrupt_and_wait()
    finally:
        child.kill()
        if burner is not None:
            burner.kill()
            burner.wait()
    text = child.text
    what = f"{name} after {delay:.3f} s: rc {child.proc.returncode}, stderr {text[-5:]}"
    if took is None:  # it had finished: then it succeeded
        assert child.proc.returncode == 0, what
        return "finished", 0.0
    assert took <= EXIT_WITHIN, f"{what}; exit {took:.2f} s after SIGINT"
    assert not [s for s in text if any(w in s for w in FORBIDDEN)], what
    committed = [p for p in outputs if child.committed(p)]
    assert child.proc.returncode == 130, what
    assert text and text[-1].endswith(": interrupted"), what
    assert sum(s.endswith(": interrupted") for s in text) == 1, what
    if name == "study":
        assert len([s for s in text if s.startswith("study: ")]) <= 1, what
    if committed and name == "simulate-scenario":  # the cases' files are one set
        assert set(committed) == set(outputs), what
    for path in outputs:
        if path in committed:
            if path.suffix:
                assert path.read_bytes() != old[path], what
            else:
                assert read_manifest(path)["command"] != "old", what
        elif path.suffix:
            assert path.read_bytes() == old[path], what
        else:
            assert read_manifest(path) == old[path], what
    expected = {p.name for p in outputs} | set(allowed)
    left = sorted(p.name for p in tmp.iterdir() if p.name not in expected)
    assert not left, f"{what}; left over: {left}"
    return ("committed" if committed else "interrupted"), took


def _random_runs(seed: int, n: int, latest: float, load_every: int = 0) -> list[tuple]:
    """``n`` interrupts of the commands in turn at seeded random moments up to ``latest`` s after
    the handler exists (a third in the first second), every ``load_every``-th under extra CPU
    load."""
    rng = random.Random(seed)
    plan = []
    for k in range(n):
        name = COMMANDS[k % len(COMMANDS)]
        delay = rng.uniform(0.0, 1.0) if rng.random() < 1 / 3 else rng.uniform(1.0, latest)
        plan.append((k, name, delay, bool(load_every) and k % load_every == 0))
    return plan


@pytest.fixture
def run_plan(tmp_path):
    def run(plan, workers):
        with cf.ThreadPoolExecutor(workers) as pool:
            futures = [
                pool.submit(_interrupt_once, name, tmp_path / f"{k:03d}-{name}", delay, load)
                for k, name, delay, load in plan
            ]
            results, failures = [], []
            for (k, *_), f in zip(plan, futures):
                try:
                    results.append(f.result())
                except AssertionError as exc:
                    failures.append(f"#{k} {str(exc).splitlines()[0]}")
            assert not failures, f"{len(failures)} of {len(plan)} failed:\n" + "\n".join(failures)
            return results

    return run


def test_interrupts_at_random_moments_of_every_command(run_plan):
    """Each command once at a seeded random moment (the 300 moments under load are slow)."""
    outcomes = [what for what, _ in run_plan(_random_runs(seed=2009, n=8, latest=3.0), 2)]
    assert outcomes.count("interrupted") >= 6, outcomes


@pytest.mark.slow
def test_300_interrupts_at_random_moments_some_under_load(run_plan):
    results = run_plan(_random_runs(seed=735, n=300, latest=8.0, load_every=4), 2)
    outcomes = [what for what, _ in results]
    slowest = max(took for _, took in results)
    print(f"\n300 interrupts: {dict(collections.Counter(outcomes))}, slowest exit {slowest:.2f} s")
    assert outcomes.count("interrupted") >= 250, outcomes


def test_a_signal_pending_before_the_handler_exists_is_obeyed(tmp_path):
    """SIGINT blocked from the start (as if Ctrl-C came during the interpreter's start-up, before
    any of the package's code): delivered as soon as the handler is in place."""

    def blocked():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})

    child = Child(["figures", "--out", str(tmp_path / "figs")], tmp_path, preexec=blocked)
    try:
        os.kill(child.proc.pid, signal.SIGINT)  # pending in the child
        child.proc.wait(timeout=CHILD_TIMEOUT)
    finally:
        child.kill()
    assert child.proc.returncode == 130 and child.text == ["airship-casadi: interrupted"]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- in this process
@pytest.fixture(autouse=True)
def python_sigint_handler():
    """This process with Python's own SIGINT handler, as at a terminal, whatever the parent left
    (a SIGINT ignored by the parent stays ignored, and the command line then installs nothing)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@contextlib.contextmanager
def pending_interrupt():
    """The command line's handler installed and a SIGINT already received (inside a deferred
    block, so only the flag is set): what a run sees after CasADi swallowed the interrupt."""
    with interrupts.handling():
        with pytest.raises(KeyboardInterrupt), interrupts.deferred():
            signal.raise_signal(signal.SIGINT)
            assert interrupts.interrupted()
        yield


def test_no_file_is_put_in_place_once_ctrl_c_was_pressed(tmp_path, slow_redelivery):
    target = tmp_path / "a.csv"
    target.write_text("old")
    with pending_interrupt(), pytest.raises(KeyboardInterrupt), atomic_file(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["a.csv"]


def test_no_folder_is_put_in_place_once_ctrl_c_was_pressed(tmp_path, slow_redelivery):
    old = _old_folder(tmp_path / "set")
    target = tmp_path / "set"
    with pending_interrupt(), pytest.raises(KeyboardInterrupt), OutputFolder(target) as out:
        (out / "new.txt").write_text("new")
    assert read_manifest(tmp_path / "set") == old
    assert [p.name for p in tmp_path.iterdir()] == ["set"]


@pytest.fixture
def slow_redelivery(monkeypatch):
    """No repeated SIGINT during the test (it checks what one signal does)."""
    monkeypatch.setattr(interrupts, "REDELIVERY", 600.0)


def test_a_signal_inside_a_deferred_block_is_raised_at_its_end(slow_redelivery):
    with interrupts.handling():
        done = []
        with pytest.raises(KeyboardInterrupt), interrupts.deferred():
            signal.raise_signal(signal.SIGINT)
            done.append("the block went on")
        assert done == ["the block went on"]
    assert not interrupts.interrupted()  # the flag lives as long as the handler
    interrupts.check()


def test_a_swallowed_interrupt_is_raised_again(tmp_path):
    """The flag set but the KeyboardInterrupt lost (as CasADi's argument conversion does): the
    signal comes again within REDELIVERY s and is raised where Python runs next."""
    with interrupts.handling():
        with contextlib.suppress(KeyboardInterrupt):  # swallowed
            signal.raise_signal(signal.SIGINT)
        start = time.monotonic()
        with pytest.raises(KeyboardInterrupt):
            while time.monotonic() - start < 5:
                time.sleep(0.01)
        assert time.monotonic() - start < 4 * interrupts.REDELIVERY


def test_atomic_files_put_every_file_in_place_or_none(tmp_path):
    paths = [tmp_path / f"{k}.csv" for k in range(3)]
    for p in paths:
        p.write_text("old")
    with pytest.raises(RuntimeError), atomic_files(*paths) as temps:
        temps[0].write_text("new")
        raise RuntimeError("the second case failed")
    assert [p.read_text() for p in paths] == ["old"] * 3
    with pytest.raises(InputError, match="nothing was written"), atomic_files(*paths) as temps:
        temps[0].write_text("new")
    assert [p.read_text() for p in paths] == ["old"] * 3
    with atomic_files(*paths) as temps:
        for t in temps:
            t.write_text("new")
    assert [p.read_text() for p in paths] == ["new"] * 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["0.csv", "1.csv", "2.csv"]
    with pytest.raises(InputError, match="distinct"), atomic_files(paths[0], paths[0]):
        pass


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_staging_left_by_a_killed_run_is_removed_by_the_next(tmp_path):
    from airship_casadi.outputs import _temp_beside

    target = tmp_path / "ctl"
    old = _old_folder(target)
    me = _temp_beside(target, "staging").name  # the naming of this host and process
    host_part = me.rsplit("-", 2)[0]
    dead = tmp_path / f"{host_part}-{_dead_pid()}-0123456789ab"
    dead.mkdir()
    (dead / "half.csv").write_text("1,2")
    alive = tmp_path / f"{host_part}-{os.getppid()}-0123456789ab"
    alive.mkdir()  # another run, still going: kept
    dead_tmp = tmp_path / f".ctl.tmp-{host_part.split('-', 1)[1]}-{_dead_pid()}-0123456789ab"
    dead_tmp.write_text("x")
    with OutputFolder(target) as out:
        (out / "new.txt").write_text("new")
    assert read_manifest(target) != old
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["ctl", alive.name])


def test_an_old_set_moved_aside_by_a_killed_run_is_put_back(tmp_path):
    from airship_casadi.outputs import _temp_beside

    target = tmp_path / "ctl"
    old = _old_folder(target)
    host_part = _temp_beside(target, "old").name.rsplit("-", 2)[0]
    aside = tmp_path / f"{host_part}-{_dead_pid()}-0123456789ab"
    os.replace(target, aside)  # killed between the two renames of a commit
    with pytest.raises(RuntimeError), OutputFolder(target):
        raise RuntimeError("this run fails")
    assert read_manifest(target) == old
    assert [p.name for p in tmp_path.iterdir()] == ["ctl"]


def test_a_stopped_pool_ends_its_workers_at_once():
    from airship_casadi.parallel import _stop, process_pool

    pool = process_pool(2)
    futures = [pool.submit(time.sleep, 30) for _ in range(2)]
    pids = [p.pid for p in pool._processes.values()]
    start = time.monotonic()
    _stop(pool)
    # asked of the system, not of the Process objects: the pool's own thread reaps its workers,
    # and a Process whose child someone else reaped reports itself alive
    while any(_running(pid) for pid in pids) and time.monotonic() - start < 5:
        time.sleep(0.02)
    assert not any(_running(pid) for pid in pids) and time.monotonic() - start < 5
    # the pool's own thread marks the futures as it reaps its workers: a moment after, on a
    # loaded machine
    done, _ = cf.wait(futures, timeout=5)
    assert len(done) == len(futures)


def _running(pid: int) -> bool:
    """Whether the process ``pid`` exists and is no zombie (Linux ``/proc``; elsewhere: exists)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
    except OSError:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def test_an_interrupt_a_controller_fell_back_on_is_not_flown(monkeypatch, slow_redelivery):
    """A solve that Ctrl-C stopped inside CasADi comes back as a failed solve, and the NMPC
    flies a fallback: the closed loop stops after that call, before the plant flies it."""
    from airship_casadi.control import loop
    from airship_casadi.control.actuators import ActuatorLimits
    from airship_casadi.control.log import Command
    from airship_casadi.control.task import Channel, Reference, TrackingTask
    from airship_casadi.model import AirshipModel
    from airship_casadi.params import AirshipParams

    model = AirshipModel(AirshipParams.as500(), time_varying_mass=True)
    task = TrackingTask(
        model,
        model.hover_state(altitude=20.0),
        model.layout.control.vector(T_main=10.0),
        ("T_main",),
        ActuatorLimits(("T_main",), {"T_main": (0.0, 25.0)}),
        {"altitude": Channel("altitude", Reference(20.0), band=5.0)},
        hold=("altitude",),
        duration=100.0,
    )

    class InterruptedSolve(loop.HeldControls):
        def __call__(self, t, x, applied):
            if t == 0.0:
                return super().__call__(t, x, applied)
            with contextlib.suppress(KeyboardInterrupt):  # CasADi: the solve "failed"
                signal.raise_signal(signal.SIGINT)
            return Command(applied.copy(), "User_Requested_Stop", 3, fallback=True)

    flown = []

    class Plant:
        def __init__(self, sim):
            self.sim = sim

        def run(self, x, t, **kwargs):
            flown.append(float(t[0]))
            return self.sim.run(x, t, **kwargs)

    real = loop.simulator_for
    monkeypatch.setattr(loop, "simulator_for", lambda *a: Plant(real(*a)))
    with interrupts.handling(), pytest.raises(KeyboardInterrupt):
        loop.run_closed_loop(task, InterruptedSolve())
    assert flown == [0.0]
