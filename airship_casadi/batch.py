"""Batch evaluation of CasADi Functions (the dynamics, its Jacobians) over many points.

:class:`BatchEvaluator` wraps ``Function.map`` (``"serial"`` or ``"thread"``) and calls it through
CasADi's zero-copy ``Function.buffer`` interface: the points are the rows of C-ordered NumPy arrays
of shape ``(N, n)``, which is exactly the column-major ``n x N`` layout that the mapped Function
reads, so no per-element conversion happens in Python. One mapped Function is built per batch size
``N`` and reused (a small LRU of sizes).

:class:`BatchDynamics` applies it to an :class:`~airship_casadi.model.AirshipModel`: ``xdot`` and
the Jacobians ``A = ∂f/∂x``, ``B = ∂f/∂u``, ``E = ∂f/∂wind`` (``AirshipModel.jacobians``) at
many (state, control, wind) points, optionally through compiled C code
(:mod:`airship_casadi.codegen`). Units and frames are the model's (SI, radians, NED wind,
body-axes velocities).

Parameter sweeps that run whole scenarios in parallel processes are in
:mod:`airship_casadi.parallel`.
"""

from __future__ import annotations

import os
from collections import OrderedDict

import casadi as ca
import numpy as np

from .codegen import compiled
from .errors import InputError, SolverError, StateError
from .model import AirshipModel
from .settings import CodegenLike, CodegenOptions

__all__ = ["PARALLELIZATIONS", "BatchEvaluator", "BatchDynamics"]

PARALLELIZATIONS = ("serial", "thread")
_MAX_SIZES = 8


def _check_parallel(parallelization: str, max_threads: int | None) -> None:
    if parallelization not in PARALLELIZATIONS:
        raise InputError(
            f"parallelization must be one of {list(PARALLELIZATIONS)}, got {parallelization!r}"
        )
    if max_threads is not None and (not isinstance(max_threads, int) or max_threads < 1):
        raise InputError(f"max_threads must be a positive integer, got {max_threads!r}")


class BatchEvaluator:
    """Evaluate ``fn`` at ``N`` points at once: ``evaluator(*inputs) -> list of arrays``.

    Each input is an array of shape ``(N, n_i)`` (one row per point) or ``(n_i,)`` (the same value
    for every point); ``fn``'s inputs must be vectors. Output ``j`` of shape ``r x c`` is returned
    as ``(N, r)`` if ``c == 1`` and ``(N, r, c)`` otherwise (sparse outputs are densified).
    ``parallelization`` is ``"serial"`` or ``"thread"`` (``max_threads`` threads). Not thread-safe:
    one evaluator per thread.
    """

    def __init__(
        self, fn: ca.Function, parallelization: str = "serial", max_threads: int | None = None
    ):
        if not isinstance(fn, ca.Function):
            raise TypeError(f"fn must be a casadi.Function, got {type(fn).__name__}")
        _check_parallel(parallelization, max_threads)
        for i in range(fn.n_in()):
            sp = fn.sparsity_in(i)
            if not (sp.is_dense() and sp.is_column()):
                raise InputError(
                    f"input {fn.name_in(i)!r} of {fn.name()!r} must be a dense column vector, "
                    f"got {sp.size1()}x{sp.size2()} with {sp.nnz()} nonzeros"
                )
        self.fn = fn
        self.parallelization = parallelization
        self.max_threads = max_threads
        self.n_in = [fn.size1_in(i) for i in range(fn.n_in())]
        self.shape_out = [(fn.size1_out(j), fn.size2_out(j)) for j in range(fn.n_out())]
        self._mapped: OrderedDict[int, tuple[ca.Function, object, object]] = OrderedDict()

    def _batch_function(self, n: int):
        """(mapped Function, buffer, trigger) for batch size n, built once per size."""
        if n in self._mapped:
            self._mapped.move_to_end(n)
            return self._mapped[n]
        if self.parallelization == "thread":
            mf = self.fn.map(n, "thread", self.max_threads or os.cpu_count() or 1)
        else:
            mf = self.fn.map(n, "serial")
        if not all(mf.sparsity_out(j).is_dense() for j in range(mf.n_out())):
            args = [ca.MX.sym(mf.name_in(i), mf.sparsity_in(i)) for i in range(mf.n_in())]
            mf = ca.Function(
                f"{mf.name()}_dense",
                args,
                [ca.densify(o) for o in mf.call(args)],
                mf.name_in(),
                mf.name_out(),
            )
        buf, trigger = mf.buffer()
        self._mapped[n] = (mf, buf, trigger)
        if len(self._mapped) > _MAX_SIZES:
            self._mapped.popitem(last=False)
        return self._mapped[n]

    def __call__(self, *inputs) -> list[np.ndarray]:
        """Evaluate at the rows of ``inputs`` (one array per input of ``fn``); see the class
        docstring."""
        if len(inputs) != len(self.n_in):
            raise InputError(
                f"{self.fn.name()} takes {len(self.n_in)} inputs {self.fn.name_in()}, got "
                f"{len(inputs)}"
            )
        arrays = [np.asarray(a, dtype=float) for a in inputs]
        n = max((a.shape[0] for a in arrays if a.ndim == 2), default=1)
        args = []
        for name, size, a in zip(self.fn.name_in(), self.n_in, arrays):
            if a.ndim == 1 and a.size == size:
                a = np.broadcast_to(a, (n, size))
            if a.shape != (n, size):
                raise InputError(
                    f"input {name!r} must have shape ({n}, {size}) or ({size},), got {a.shape}"
                )
            args.append(np.ascontiguousarray(a))
        _, buf, trigger = self._batch_function(n)
        outs = [
            np.empty((n, c, r)) for r, c in self.shape_out
        ]  # column-major r x (c N) = C-order (N, c, r)
        for i, a in enumerate(args):
            buf.set_arg(i, memoryview(a))
        for j, o in enumerate(outs):
            buf.set_res(j, memoryview(o))
        trigger()
        if buf.ret() != 0:
            raise SolverError(
                f"evaluation of {self.fn.name()} over {n} points failed", status=str(buf.ret())
            )
        return [
            o[:, 0, :] if c == 1 else o.transpose(0, 2, 1)
            for o, (r, c) in zip(outs, self.shape_out)
        ]


class BatchDynamics:
    """The model's dynamics and Jacobians at many points (rows), optionally compiled.

    ``model``: the :class:`~airship_casadi.model.AirshipModel`. ``parallelization`` and
    ``max_threads``: as for :class:`BatchEvaluator`. ``codegen`` (a
    :class:`~airship_casadi.settings.CodegenOptions` or ``False``, ``True``, ``"auto"``) is passed
    to :func:`airship_casadi.codegen.compiled`; the Functions are built (and compiled) on first use.

    The methods take ``X``: ``(N, nx)`` states, ``U``: ``(N, nu)`` or ``(nu,)`` controls and
    ``W``: ``(N, nw)``, ``(nw,)`` or ``None`` (no wind); SI units, radians, NED wind.
    """

    def __init__(
        self,
        model: AirshipModel,
        parallelization: str = "serial",
        max_threads: int | None = None,
        codegen: CodegenLike = False,
    ):
        _check_parallel(parallelization, max_threads)
        self.model = model
        self._opts = dict(parallelization=parallelization, max_threads=max_threads)
        self._codegen = CodegenOptions.of(codegen)
        self._f: BatchEvaluator | None = None  # built on first use (compiling takes time)
        self._jac: BatchEvaluator | None = None

    def _inputs(self, X, U, W) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        m = self.model
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.ndim != 2 or X.shape[1] != m.nx:
            raise StateError(
                f"states must have shape (N, {m.nx}) with columns {list(m.state_names)}, got "
                f"{X.shape}"
            )
        W = np.zeros(m.nw) if W is None else np.asarray(W, dtype=float)
        U = np.asarray(U, dtype=float)
        for name, a in (("states", X), ("controls", U), ("wind", W)):
            if not np.all(np.isfinite(a)):
                raise (StateError if name == "states" else InputError)(f"{name} must be finite")
        return X, U, W

    def xdot(self, X, U, W=None) -> np.ndarray:
        """State derivatives ``(N, nx)`` at the rows of ``X``, ``U``, ``W`` (see the class
        docstring)."""
        if self._f is None:
            self._f = BatchEvaluator(compiled(self.model.f, self._codegen), **self._opts)
        return self._f(*self._inputs(X, U, W))[0]

    def jacobians(self, X, U, W=None) -> dict[str, np.ndarray]:
        """``xdot`` ``(N, nx)``, ``A`` ``(N, nx, nx)``, ``B`` ``(N, nx, nu)``, ``E`` ``(N, nx, nw)``
        at the rows of ``X``, ``U``, ``W`` (see the class docstring)."""
        if self._jac is None:
            jac = self.model.jacobians  # the project's one A, B, E Function
            self._jac = BatchEvaluator(compiled(jac, self._codegen), **self._opts)
        xdot, A, B, E = self._jac(*self._inputs(X, U, W))
        return {"xdot": xdot, "A": A, "B": B, "E": E}
