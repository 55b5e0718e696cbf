"""Optional C code generation of CasADi Functions, compiled with the system C compiler and cached.

:func:`compiled` turns any code-generatable ``casadi.Function`` (the dynamics, its Jacobians, an
integrator step, a mapped batch …) into an equivalent Function backed by a shared library;
:func:`compiled_nlpsol` does the same for the functions an ``nlpsol`` solver calls (objective,
constraints, their derivatives, the Lagrangian Hessian). Both return the plain SX/MX version when
code generation is switched off or impossible. With ``lookup=True`` and code generation off they
only look: a library that an earlier run with code generation on left in the cache is used
(checked as below), and nothing is compiled or written: who compiled once runs compiled code
afterwards without asking for it, and no compiler ever runs on the critical path.

Cache. Libraries live in one directory: the ``cache_dir`` argument, else the environment variable
``AIRSHIP_CASADI_CACHE``, else ``$XDG_CACHE_HOME/airship_casadi/codegen`` (default
``~/.cache/airship_casadi/codegen``). An entry is keyed by the SHA-256 of the Function's serialized
form, the CasADi version, the compiler (path and version string) and the flags. It is only used
after checking (1) its metadata names the same key, (2) the library's SHA-256 equals the stored one
and (3) a test evaluation at fixed pseudo-random inputs agrees with the SX/MX Function; otherwise it
is rebuilt. Files are written under unique names and renamed into place, so concurrent processes
never see a half-written entry.

Optimisation level. ``DEFAULT_FLAGS = ("-O1",)``: measured with ``bench/bench_codegen.py``, for the
dynamics and its Jacobians -O1 compiles in 0.1-0.8 s and evaluates as fast as -O2/-O3 (within
noise), while -O0 evaluates 2-4x slower. Very large SX functions (e.g. an RK4 interval of 10
inlined sub-steps with its Jacobian, 4e5 instructions) take minutes at -O1 (27 s at -O0): pass
``flags=("-O0",)`` or build them from MX calling ``f`` (which compiles in seconds).

The switch is :class:`~airship_casadi.settings.CodegenOptions` (or its shorthands ``False``,
``True``, ``"auto"``), off by default as everywhere in the package. ``enabled=False`` returns the
Function unchanged; ``"auto"`` compiles when a compiler is found and otherwise falls back to the
SX virtual machine with one warning per distinct reason and process (also when the Function
cannot be code-generated or the compiler fails); ``True`` insists and raises
:class:`~airship_casadi.errors.CompilationError` instead of falling back.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import time
import uuid
import warnings
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from pathlib import Path

import casadi as ca
import numpy as np

from .errors import CompilationError
from .settings import DEFAULT_FLAGS, CodegenLike, CodegenOptions

__all__ = [
    "CACHE_ENV",
    "DEFAULT_FLAGS",
    "CompilationError",
    "compiled",
    "compiled_nlpsol",
    "default_cache_dir",
    "find_compiler",
    "clear_warnings",
    "STALE_AFTER",
    "AUTO_COMPILE_BUDGET",
    "compile_estimate",
    "in_cache",
]

CACHE_ENV = "AIRSHIP_CASADI_CACHE"
_FORMAT = "airship_casadi-codegen-1"
_CHECK_RTOL, _CHECK_ATOL = 1e-8, 1e-10
#: nlpsol options that give a derivative Function (compiled into the library with the others).
_DERIVATIVE_OPTIONS = ("hess_lag", "jac_g", "grad_f")
#: The functions an nlpsol calls, as ``generate_dependencies`` writes them (those present are used).
_NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")

#: The fallback reasons already warned about in this process (one warning per distinct reason:
#: a sweep that cannot compile warns once, not per point). Bounded by the few reasons there are
#: (no compiler, a failed compilation per Function); :func:`clear_warnings` empties it.
_warned: set[str] = set()


# ----------------------------------------------------------------------------- environment
def default_cache_dir() -> Path:
    """The cache directory: ``$AIRSHIP_CASADI_CACHE``, else the user cache dir (see the module
    doc)."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "airship_casadi" / "codegen"


def find_compiler() -> str | None:
    """Path of the C compiler: ``$CC`` if set, else the first of ``cc``, ``gcc``, ``clang`` on
    PATH."""
    candidates = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for name in candidates:
        path = shutil.which(name)
        if path:
            return path
    return None


@cache
def _compiler_version(compiler: str) -> str:
    try:
        out = subprocess.run([compiler, "--version"], capture_output=True, text=True, timeout=30)
        return out.stdout.splitlines()[0] if out.stdout else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def _fallback(reason: str, enabled: bool | str) -> None:
    """Raise when code generation was required; otherwise warn once per distinct reason."""
    if enabled is True:
        raise CompilationError(reason)
    if reason not in _warned:
        _warned.add(reason)
        warnings.warn(
            f"{reason}; using the uncompiled CasADi Function (SX/MX virtual machine) instead",
            RuntimeWarning,
            stacklevel=3,
        )


# ----------------------------------------------------------------------------- public API
def compiled(
    fn: ca.Function,
    codegen: CodegenLike = False,
    *,
    with_jacobian: bool = False,
    test_point: Sequence | None = None,
    lookup: bool = False,
) -> ca.Function:
    """A compiled equivalent of ``fn`` (same name, inputs and outputs), loaded with
    ``casadi.external``.

    Parameters
    ----------
    fn : casadi.Function
        The Function to compile (SX or MX, any code-generatable content).
    codegen : CodegenOptions, bool or "auto"
        Whether and how (:class:`~airship_casadi.settings.CodegenOptions`: switch, cache
        directory, flags, compiler, verbosity); ``False`` (default) returns ``fn`` itself.
    with_jacobian : bool
        Also compile ``fn.jacobian()`` into the library, so that consumers that need first
        derivatives (CVODES, rootfinders, ``jacobian()`` calls) use compiled code for them too.
    test_point : sequence, optional
        The inputs at which the library is checked against ``fn`` (default pseudo-random in
        [-1, 1]; give one where ``fn`` is defined, e.g. a QP that has a solution).
    lookup : bool
        With code generation off: use the library already in the cache for ``fn`` (that a run
        with code generation on compiled, same cache directory, flags and compiler), after the
        same checks; never compile, write or warn. No entry, no compiler, or a cache folder not
        safe to load from: ``fn``.

    Returns
    -------
    casadi.Function
        The compiled Function, or ``fn`` when compiling is off (and nothing was found) or fell
        back.

    Examples
    --------
    >>> import casadi as ca
    >>> x = ca.SX.sym("x")
    >>> f = ca.Function("f_never_compiled", [x], [x**2])
    >>> compiled(f, lookup=True) is f  # not in the cache: the Function itself, nothing compiled
    True
    """
    opts = CodegenOptions.of(codegen)
    if not isinstance(fn, ca.Function):
        raise TypeError(f"fn must be a casadi.Function, got {type(fn).__name__}")
    if not opts.on and not (lookup and _has_entry(fn.name(), opts)):
        return fn
    refs = {fn.name(): fn}
    if with_jacobian:
        jac = fn.jacobian()
        refs[jac.name()] = jac
    points = {} if test_point is None else {fn.name(): list(test_point)}
    key_parts = [fn.serialize(), str(with_jacobian)]
    lib = _library(fn.name(), refs, key_parts, opts, points, build=opts.on)
    return fn if lib is None else ca.external(fn.name(), str(lib))


def compiled_nlpsol(
    name: str,
    plugin: str,
    nlp: Mapping,
    opts: Mapping | None = None,
    codegen: CodegenLike = False,
    lookup: bool = False,
) -> ca.Function:
    """``casadi.nlpsol(name, plugin, nlp, opts)`` whose NLP functions run as compiled C code.

    The solver is first built as usual (its options, e.g. ``expand``, apply); the functions it
    calls (``nlp``, ``nlp_f``, ``nlp_g``, ``nlp_grad_f``, ``nlp_jac_g``, ``nlp_hess_l`` …) are
    generated, compiled, cached and checked like :func:`compiled`, and a solver of the same
    plugin and options is returned that loads them from the library.

    Parameters
    ----------
    name, plugin, nlp, opts : str, str, dict, dict
        As for ``casadi.nlpsol`` (e.g. ``"ipopt"``, ``{"x": ..., "f": ..., "g": ...}``, solver
        options); ``plugin`` and the options not prefixed by the plugin's name (e.g.
        ``expand``) are part of the cache key.
    codegen : CodegenOptions, bool or "auto"
        As for :func:`compiled`; ``False`` (default) returns the plain solver.
    lookup : bool
        With code generation off: the functions from a library already in the cache, as for
        :func:`compiled` (never compiled).

    Returns
    -------
    casadi.Function
        The solver.
    """
    cg = CodegenOptions.of(codegen)
    opts = dict(opts or {})
    solver = ca.nlpsol(name, plugin, dict(nlp), opts)
    if not cg.on and not (lookup and _has_entry(f"{name}_nlp", cg)):
        return solver
    refs = {"nlp": solver.oracle()}
    refs.update(
        {n: _named(solver.get_function(n), n) for n in _NLP_FUNCTIONS if solver.has_function(n)}
    )
    # the plugin's own options (e.g. "ipopt.max_iter", warm-start settings) do not change the
    # generated functions, so they are left out of the cache key
    shaping = {k: v for k, v in opts.items() if not k.startswith(f"{plugin}.")}
    key_parts = [
        solver.oracle().serialize(),
        plugin,
        repr(sorted(shaping.items(), key=lambda kv: kv[0])),
    ]
    lib = _library(f"{name}_nlp", refs, key_parts, cg, build=cg.on)
    if lib is None:
        return solver
    # the library holds the (already expanded) functions; "expand" would wrap the external oracle in
    # an SX call node and make the solver differentiate it again, which an external cannot do; a
    # user-given derivative Function (hess_lag, jac_g, grad_f) is in the library too, compiled
    loaded = {k: v for k, v in opts.items() if k not in ("expand", *_DERIVATIVE_OPTIONS)}
    return ca.nlpsol(name, plugin, str(lib), loaded)


def _named(fn: ca.Function, name: str) -> ca.Function:
    """``fn`` under the name the solver looks for in a library (a user-given ``hess_lag``, say,
    has its own name): an MX wrapper calling it."""
    if fn.name() == name:
        return fn
    args = fn.mx_in()
    return ca.Function(name, args, fn.call(args), fn.name_in(), fn.name_out())


# ----------------------------------------------------------------------------- cache entries
def _library(
    stem: str,
    refs: Mapping[str, ca.Function],
    key_parts: Iterable[str],
    opts: CodegenOptions,
    points: Mapping[str, list] | None = None,
    build: bool = True,
) -> Path | None:
    """Path of a verified library holding ``refs`` (built if needed), or None after a fallback;
    with ``build`` False only an entry already in the cache, else None (no warning, nothing
    written)."""
    enabled, flags, verbose = opts.enabled, opts.flags, opts.verbose
    directory = _directory(opts)
    compiler = opts.compiler or find_compiler()
    if compiler is None or shutil.which(compiler) is None:
        if build:
            _fallback(
                "no C compiler found (set CC or install cc/gcc/clang): code generation is off",
                enabled,
            )
        return None
    h = hashlib.sha256()
    for part in (
        _FORMAT,
        ca.__version__,
        compiler,
        _compiler_version(compiler),
        " ".join(flags),
        *key_parts,
    ):
        h.update(part.encode())
        h.update(b"\0")
    key = h.hexdigest()
    try:
        _private_folder(directory)
    except CompilationError as exc:
        if build:
            _fallback(str(exc), enabled)
        return None
    meta_path = directory / f"{stem}-{key[:16]}.json"
    lib = _trusted(meta_path, key, refs, points)
    if lib is not None or not build:
        return lib
    try:
        return _build(directory, meta_path, key, refs, compiler, flags, verbose, enabled, points)
    except CompilationError as exc:
        _fallback(str(exc), enabled)
        return None


def _directory(opts: CodegenOptions) -> Path:
    """The cache folder of ``opts``."""
    return Path(opts.cache_dir).expanduser() if opts.cache_dir is not None else default_cache_dir()


def in_cache(name: str, codegen: CodegenLike = False) -> bool:
    """Whether the cache of ``codegen`` holds an entry for a Function named ``name`` (of any
    key): the cheap look before building a Function only to look it up with
    :func:`compiled` ``lookup=True``, which then checks the entry.

    Examples
    --------
    >>> in_cache("f_never_compiled")
    False
    """
    return _has_entry(name, CodegenOptions.of(codegen))


def _has_entry(stem: str, opts: CodegenOptions) -> bool:
    """Whether the cache of ``opts`` holds any entry named ``stem`` (a look before hashing)."""
    return any(_directory(opts).glob(f"{stem}-*.json"))


def _private_folder(directory: Path) -> None:
    """Make sure the cache folder exists and is the user's alone (created with mode 0700).

    A library in the cache is loaded into this process, and loading a shared library runs its
    constructors: a folder that someone else can write to (or that another user owns) could hold
    a planted library with a matching entry, so it is refused, not used."""
    if directory.exists() and not directory.is_dir():
        raise CompilationError(f"the codegen cache {str(directory)!r} is not a folder")
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        raise CompilationError(
            f"cannot create the codegen cache {str(directory)!r}: {exc.strerror}"
        ) from None
    problem = _unsafe(directory, directory.stat(), parent=False)
    for parent in directory.resolve().parents:  # whoever may replace the folder owns it too
        problem = problem or _unsafe(parent, parent.stat(), parent=True)
    if problem:
        raise CompilationError(
            f"the codegen cache {str(directory)!r}: {problem}: refusing to load or build code "
            "there; point AIRSHIP_CASADI_CACHE (or cache_dir) at a folder of your own with mode "
            "700, below folders only you (or root) can write"
        )
    if not os.access(directory, os.W_OK | os.X_OK):
        raise CompilationError(f"cannot write into the codegen cache {str(directory)!r}")


def _unsafe(path: Path, st: os.stat_result, parent: bool) -> str:
    """Why the folder ``path`` (with the status ``st``) cannot hold a trusted cache, or ``""``:
    owned by another user (a parent may also be root's), or writable by group or others (a
    parent may be, with the sticky bit, as /tmp: then nobody else can rename what is in it)."""
    where = f"the folder above it, {str(path)!r}," if parent else "it"
    mode = stat.S_IMODE(st.st_mode)
    if st.st_uid != os.geteuid() and not (parent and st.st_uid == 0):
        return f"{where} is owned by someone else (uid {st.st_uid}; you are uid {os.geteuid()})"
    if mode & 0o022 and not (parent and mode & stat.S_ISVTX):
        return f"{where} can be written by others (mode {mode:o})"
    return ""


def _own_file(path: Path) -> bool:
    """Whether ``path`` is a regular file of this user that nobody else may write."""
    try:
        st = path.lstat()
    except OSError:
        return False
    return stat.S_ISREG(st.st_mode) and st.st_uid == os.geteuid() and not st.st_mode & 0o022


def _trusted(
    meta_path: Path, key: str, refs: Mapping[str, ca.Function], points=None
) -> Path | None:
    """The entry's library if its key, file hash and a test evaluation all check out."""
    try:
        if not _own_file(meta_path):
            return None
        meta = json.loads(meta_path.read_text())
        lib = meta_path.parent / meta["library"]
        ok = (
            _own_file(lib)
            and Path(meta["library"]).name == meta["library"]  # no path outside the cache
            and meta.get("format") == _FORMAT
            and meta.get("key") == key
            and sorted(meta.get("functions", [])) == sorted(refs)
            and _sha256(lib) == meta.get("sha256")
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return lib if ok and _agrees(lib, refs, points) else None


def _build(
    directory: Path,
    meta_path: Path,
    key: str,
    refs: Mapping[str, ca.Function],
    compiler: str,
    flags: tuple[str, ...],
    verbose: bool,
    enabled: bool | str = True,
    points: Mapping[str, list] | None = None,
) -> Path:
    stem = meta_path.stem
    token = uuid.uuid4().hex[:12]
    try:
        directory.mkdir(parents=True, exist_ok=True)
        cname = f"{stem.replace('-', '_')}_{token}"
        gen = ca.CodeGenerator(f"{cname}.c", {"with_header": False})
        for fn in refs.values():
            gen.add(fn)
        source = Path(gen.generate(str(directory) + os.sep))
    except RuntimeError as exc:
        raise CompilationError(
            f"cannot generate C code for {sorted(refs)}: {str(exc).splitlines()[-1]}"
        ) from None
    if "#error Code generation not supported" in source.read_text():  # e.g. CVODES inside
        source.unlink(missing_ok=True)
        raise CompilationError(
            f"cannot generate C code for {sorted(refs)}: it contains a Function type "
            "without code generation (e.g. a CVODES integrator)"
        )
    lib = directory / f"{stem}.{token}.so"
    tmp = directory / f".{stem}.{token}.so.tmp"
    cmd = [compiler, *flags, "-fPIC", "-shared", str(source), "-o", str(tmp), "-lm"]
    seconds = compile_estimate(source.stat().st_size)
    if enabled == "auto" and seconds > AUTO_COMPILE_BUDGET:
        source.unlink(missing_ok=True)
        raise CompilationError(
            f"compiling {', '.join(refs)} would take about {seconds:.0f} s (more than the "
            f"{AUTO_COMPILE_BUDGET:g} s that codegen 'auto' spends on one library); ask for "
            "codegen on (True) to compile it once into the cache"
        )
    if verbose:
        print(
            f"airship_casadi: compiling {', '.join(refs)} ({Path(compiler).name} "
            f"{' '.join(flags)}, about {seconds:.1f} s, once) into {directory}",
            file=sys.stderr,
            flush=True,
        )
    try:
        run = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as exc:
        raise CompilationError(f"cannot run the C compiler {compiler!r}: {exc}") from None
    finally:
        source.unlink(missing_ok=True)
    if run.returncode != 0:
        tmp.unlink(missing_ok=True)
        tail = " | ".join(run.stderr.strip().splitlines()[-3:])
        raise CompilationError(
            f"C compilation failed ({' '.join(cmd[:3])} …, exit {run.returncode}): {tail}"
        )
    os.replace(tmp, lib)
    if not _agrees(lib, refs, points):
        lib.unlink(missing_ok=True)
        raise CompilationError(
            f"compiled {sorted(refs)} disagrees with the CasADi Function at the test point"
        )
    meta = {
        "format": _FORMAT,
        "key": key,
        "functions": sorted(refs),
        "library": lib.name,
        "sha256": _sha256(lib),
        "compiler": compiler,
        "flags": list(flags),
        "casadi": ca.__version__,
    }
    tmp_meta = directory / f".{meta_path.name}.{token}.tmp"
    tmp_meta.write_text(json.dumps(meta, indent=1))
    os.replace(tmp_meta, meta_path)
    _remove_stale(directory, stem, keep=lib)
    return lib


#: Longest estimated compilation (s) that ``codegen="auto"`` starts for a library not yet in the
#: cache; a longer one runs in the virtual machine instead (with one warning saying how long it
#: would take). A cached library is always used.
AUTO_COMPILE_BUDGET = 2.0


def compile_estimate(source_bytes: int) -> float:
    """Estimated compilation time (s) at -O1 of a generated C file of ``source_bytes`` bytes:
    0.08 s + 6 µs per byte, measured on this project's functions (the dynamics, its Jacobian, the
    outputs: 9–95 kB, 0.14–0.67 s on 2 cores); very large files take longer than this.

    Parameters
    ----------
    source_bytes : int
        Size of the generated C source (bytes).

    Returns
    -------
    float
    """
    return 0.08 + 6e-6 * source_bytes


#: Age (s) after which a library that no entry names any more, or a leftover temporary file, is
#: deleted. A library is never deleted when it is younger: another process may have read the old
#: entry and be about to load its library.
STALE_AFTER = 600.0


def _remove_stale(directory: Path, stem: str, keep: Path) -> None:
    """Delete this entry's replaced libraries and leftover temporaries older than
    :data:`STALE_AFTER` (concurrent builds of one entry each leave a library; the last one wins)."""
    now = time.time()
    for path in list(directory.glob(f"{stem}.*.so")) + list(directory.glob(f".{stem}*.tmp")):
        try:
            if path != keep and now - path.lstat().st_mtime > STALE_AFTER and _own_file(path):
                path.unlink()
        except OSError:  # another process removed it first
            pass


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _agrees(lib: Path, refs: Mapping[str, ca.Function], points=None) -> bool:
    """Every function of the library equals its reference at fixed pseudo-random inputs (or at
    ``points[name]``, the inputs given for it)."""
    rng = np.random.default_rng(20090735)
    for name, ref in refs.items():
        try:
            ext = ca.external(name, str(lib))
        except RuntimeError:
            return False
        if ext.n_in() != ref.n_in() or ext.n_out() != ref.n_out():
            return False
        args = [
            ca.DM(ref.sparsity_in(i), rng.uniform(-1.0, 1.0, ref.nnz_in(i)))
            for i in range(ref.n_in())
        ]
        args = (points or {}).get(name, args)
        try:
            got, want = ext.call(args), ref.call(args)
        except RuntimeError:
            return False
        for g, w in zip(got, want):
            if g.sparsity() != w.sparsity():
                return False
            if not np.allclose(
                np.array(g.nonzeros()),
                np.array(w.nonzeros()),
                rtol=_CHECK_RTOL,
                atol=_CHECK_ATOL,
                equal_nan=True,
            ):
                return False
    return True


def clear_warnings() -> None:
    """Forget which fallback warnings were already issued (they are issued once per process)."""
    _warned.clear()
