"""Code generation: compiled == SX, cache hits, corrupt/stale entries rebuilt, no-compiler
fallback."""

from __future__ import annotations

import json
import os
import re
import warnings

import casadi as ca
import numpy as np
import pytest

from airship_casadi import codegen
from airship_casadi.codegen import CompilationError, compiled, compiled_nlpsol
from airship_casadi.settings import CodegenOptions

needs_cc = pytest.mark.skipif(
    codegen.find_compiler() is None, reason="no C compiler on this machine"
)


@pytest.fixture(autouse=True)
def _fresh_warnings():
    codegen.clear_warnings()
    yield
    codegen.clear_warnings()


def cg(enabled="auto", **options) -> CodegenOptions:
    """Code generation switched on (``"auto"`` unless given) with ``options``."""
    return CodegenOptions(enabled, **options)


def _small():
    a = ca.SX.sym("a", 3)
    return ca.Function(
        "small", [a], [ca.vertcat(ca.sin(a[0]) * a[1], ca.exp(a[2]) - a[0] ** 2)], ["x"], ["y"]
    )


def _entries(cache):
    return sorted(p.name for p in cache.iterdir() if not p.name.startswith("."))


def _compile_count(capsys) -> int:
    return capsys.readouterr().err.count("airship_casadi: compiling")


@needs_cc
def test_compiled_dynamics_and_jacobian_equal_sx(model, tmp_path):
    cf = compiled(model.f, cg(cache_dir=tmp_path, verbose=False), with_jacobian=True)
    assert cf.class_name() == "External" and cf.name() == model.f.name()
    assert cf.name_in() == model.f.name_in() and cf.name_out() == model.f.name_out()
    rng = np.random.default_rng(0)
    X = np.column_stack([rng.normal(size=(50, 12)), rng.uniform(0, 1.97, 50)])
    X[:, model.index("theta")] = rng.uniform(-1.2, 1.2, 50)
    U = rng.uniform(-20, 20, (50, 5))
    W = rng.normal(size=(50, 6))
    np.testing.assert_allclose(
        np.array(cf.map(50)(X.T, U.T, W.T)),
        np.array(model.f.map(50)(X.T, U.T, W.T)),
        rtol=1e-12,
        atol=1e-12,
    )
    # the Jacobian comes from the library too and equals the SX one
    jac_c, jac_s = cf.jacobian(), model.f.jacobian()
    assert jac_c.class_name() == "External"
    zero = ca.DM.zeros(model.nx)
    for a, b in zip(jac_c(X[0], U[0], W[0], zero), jac_s(X[0], U[0], W[0], zero)):
        np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-12)


@needs_cc
def test_cache_hit_builds_once_and_key_depends_on_function_and_flags(tmp_path, capsys):
    f = _small()
    compiled(f, cg(cache_dir=tmp_path))
    assert _compile_count(capsys) == 1
    again = compiled(f, cg(cache_dir=tmp_path))
    assert _compile_count(capsys) == 0  # served from the cache
    np.testing.assert_allclose(
        np.array(again([0.3, -2.0, 0.1])), np.array(f([0.3, -2.0, 0.1])), rtol=1e-14
    )
    assert len([n for n in _entries(tmp_path) if n.endswith(".json")]) == 1
    compiled(f, cg(cache_dir=tmp_path, flags=("-O2",)))  # other flags: other entry
    a = ca.SX.sym("a", 3)
    compiled(
        ca.Function("small", [a], [ca.vertcat(a[0], a[1])], ["x"], ["y"]), cg(cache_dir=tmp_path)
    )  # other body
    assert _compile_count(capsys) == 2
    assert len([n for n in _entries(tmp_path) if n.endswith(".json")]) == 3


@needs_cc
def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path / "env-cache"))
    assert codegen.default_cache_dir() == tmp_path / "env-cache"
    compiled(_small(), cg(verbose=False))
    assert any(n.endswith(".so") for n in _entries(tmp_path / "env-cache"))


@needs_cc
@pytest.mark.parametrize(
    "damage", ["garbage_library", "wrong_key", "wrong_function_same_hash", "missing_library"]
)
def test_damaged_cache_entry_is_rebuilt_not_trusted(tmp_path, capsys, damage):
    f = _small()
    compiled(f, cg(cache_dir=tmp_path, verbose=True))
    assert _compile_count(capsys) == 1
    meta_path = next(tmp_path.glob("small-*.json"))
    meta = json.loads(meta_path.read_text())
    lib = tmp_path / meta["library"]
    if damage == "garbage_library":
        lib.write_bytes(b"\x7fELF not really a library")
    elif damage == "wrong_key":
        meta["key"] = "0" * 64
        meta_path.write_text(json.dumps(meta))
    elif damage == "wrong_function_same_hash":
        # a valid library of a *different* function under the same name, with a matching stored hash
        a = ca.SX.sym("a", 3)
        impostor = compiled(
            ca.Function("small", [a], [ca.vertcat(a[0], a[1])], ["x"], ["y"]),
            cg(cache_dir=tmp_path / "other", verbose=False),
        )
        assert impostor.class_name() == "External"
        other_lib = next((tmp_path / "other").glob("*.so"))
        lib.write_bytes(other_lib.read_bytes())
        meta["sha256"] = codegen._sha256(lib)
        meta_path.write_text(json.dumps(meta))
    else:
        lib.unlink()
    capsys.readouterr()
    rebuilt = compiled(f, cg(cache_dir=tmp_path, verbose=True))
    assert _compile_count(capsys) == 1
    np.testing.assert_allclose(
        np.array(rebuilt([0.3, -2.0, 0.1])), np.array(f([0.3, -2.0, 0.1])), rtol=1e-14
    )
    compiled(f, cg(cache_dir=tmp_path, verbose=True))  # and the rebuilt entry is trusted again
    assert _compile_count(capsys) == 0


def test_no_compiler_falls_back_with_one_warning(tmp_path, monkeypatch):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    f = _small()
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        g = compiled(f, cg(cache_dir=tmp_path))
    assert g is f
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a second fallback stays silent
        assert compiled(f, cg(cache_dir=tmp_path)) is f
    with pytest.raises(CompilationError, match="no C compiler"):
        compiled(f, cg(True, cache_dir=tmp_path))
    assert not tmp_path.exists() or _entries(tmp_path) == []


def test_disabled_and_bad_switch(tmp_path):
    f = _small()
    assert compiled(f, cg(False, cache_dir=tmp_path)) is f
    with pytest.raises(ValueError, match="codegen must be True, False or 'auto'"):
        compiled(f, "yes")
    with pytest.raises(TypeError, match=r"casadi\.Function"):
        compiled(lambda x: x)


@needs_cc
def test_function_without_code_generation_falls_back_or_raises(tmp_path):
    x = ca.SX.sym("x")
    cvodes = ca.integrator("I", "cvodes", {"x": x, "ode": -x}, 0, 1.0)
    with pytest.warns(RuntimeWarning, match="cannot generate C code"):
        assert compiled(cvodes, cg(cache_dir=tmp_path)) is cvodes
    with pytest.raises(CompilationError, match="cannot generate C code"):
        compiled(cvodes, cg(True, cache_dir=tmp_path))


@needs_cc
def test_compiler_failure_is_reported(tmp_path):
    with pytest.raises(CompilationError, match="C compilation failed"):
        compiled(_small(), cg(True, cache_dir=tmp_path, flags=("-not-a-flag-for-any-compiler",)))


@needs_cc
def test_compiled_nlpsol_solves_like_the_sx_solver(tmp_path, capsys):
    z = ca.SX.sym("z", 2)
    a, b = ca.vertsplit(z)
    nlp = {"x": z, "f": (a - 1) ** 2 + (b - 2) ** 4 + a * b, "g": a + b}
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    ref = ca.nlpsol("s", "ipopt", nlp, opts)(x0=[0, 0], lbg=1, ubg=1)
    fast = compiled_nlpsol("s", "ipopt", nlp, opts, cg(cache_dir=tmp_path))
    assert _compile_count(capsys) == 1
    sol = fast(x0=[0, 0], lbg=1, ubg=1)
    assert fast.stats()["success"]
    np.testing.assert_allclose(np.array(sol["x"]), np.array(ref["x"]), rtol=1e-9, atol=1e-12)
    compiled_nlpsol("s", "ipopt", nlp, opts, cg(cache_dir=tmp_path))
    assert _compile_count(capsys) == 0


def _compile_and_eval(cache: str, point: float) -> list[float]:
    return (
        np.array(compiled(_small(), cg(True, cache_dir=cache, verbose=False))([point, 1.0, 0.5]))
        .ravel()
        .tolist()
    )


@needs_cc
def test_concurrent_processes_share_one_cache_entry(tmp_path):
    from airship_casadi.parallel import run_scenarios

    res = run_scenarios(
        _compile_and_eval,
        {"cache": [str(tmp_path)], "point": [0.1, 0.2, 0.3, 0.4]},
        workers=2,
        progress=False,
    )
    for r in res:
        np.testing.assert_allclose(
            r.value, np.array(_small()([r.scenario["point"], 1.0, 0.5])).ravel(), rtol=1e-14
        )
    assert len(list(tmp_path.glob("small-*.json"))) == 1
    assert not list(tmp_path.glob(".*.tmp"))  # no half-written files left behind


# ----------------------------------------------------------------------------- a private cache
def test_the_cache_folder_is_created_private(tmp_path):
    cache = tmp_path / "new" / "cache"
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    compiled(_small(), cg(True, cache_dir=cache, verbose=False))
    assert cache.stat().st_mode & 0o777 == 0o700


@needs_cc
def test_a_cache_others_can_write_is_refused_and_nothing_is_loaded(tmp_path):
    shared = tmp_path / "shared"
    f = _small()
    compiled(f, cg(True, cache_dir=shared, verbose=False))  # a valid entry …
    shared.chmod(0o777)  # … in a folder anyone could have planted it in
    with pytest.warns(RuntimeWarning, match=r"can be written by others .* refusing to load"):
        g = compiled(f, cg("auto", cache_dir=shared, verbose=False))
    assert g is f  # the SX Function, not the library
    with pytest.raises(CompilationError, match=rf"{shared}.*mode 777"):
        compiled(f, cg(True, cache_dir=shared))


def test_a_cache_below_a_folder_others_can_write_is_refused(tmp_path):
    """Whoever can write the folder above the cache can replace the cache itself."""
    above = tmp_path / "above"
    cache = above / "cache"
    cache.mkdir(parents=True, mode=0o700)
    above.chmod(0o777)
    with pytest.raises(
        CompilationError,
        match=rf"the folder above it, '{above}', can be written by others "
        r"\(mode 777\)",
    ):
        codegen._private_folder(cache)
    above.chmod(0o1777)  # sticky, as /tmp: nobody else may rename the cache
    codegen._private_folder(cache)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="needs root to chown")
def test_a_cache_owned_by_someone_else_says_so(tmp_path):
    cache = tmp_path / "theirs"
    cache.mkdir(mode=0o700)
    os.chown(cache, 12345, 12345)
    with pytest.raises(
        CompilationError,
        match=r"'.*theirs': it is owned by someone else "
        r"\(uid 12345; you are uid 0\)",
    ):
        codegen._private_folder(cache)
    above = tmp_path / "above"
    (above / "cache").mkdir(parents=True, mode=0o700)
    os.chown(above, 12345, 12345)
    with pytest.raises(
        CompilationError,
        match=r"the folder above it, '.*above', is owned by "
        r"someone else",
    ):
        codegen._private_folder(above / "cache")


@needs_cc
def test_a_planted_library_with_a_matching_entry_is_not_trusted(tmp_path):
    """A file in the cache that is writable by others is never loaded, even with a valid hash."""
    cache = tmp_path / "cache"
    f = _small()
    compiled(f, cg(True, cache_dir=cache, verbose=False))
    (meta_path,) = cache.glob("small-*.json")
    lib = cache / json.loads(meta_path.read_text())["library"]
    lib.chmod(0o666)
    assert (
        codegen._trusted(meta_path, json.loads(meta_path.read_text())["key"], {"small": f}) is None
    )


@pytest.mark.parametrize("kind", ["file", "below_a_file"])
def test_a_cache_path_that_cannot_be_a_folder_falls_back_naming_it(tmp_path, kind):
    target = tmp_path / "plain"
    target.write_text("")
    cache = target if kind == "file" else target / "sub"
    f = _small()
    with pytest.warns(RuntimeWarning, match=rf"codegen cache '{cache}'"):
        assert compiled(f, cg("auto", cache_dir=cache)) is f
    with pytest.raises(CompilationError, match="codegen cache"):
        compiled(f, cg(True, cache_dir=cache))


@needs_cc
def test_replaced_libraries_are_removed_once_stale(tmp_path):
    import os
    import time as _time

    cache = tmp_path / "cache"
    f = _small()
    compiled(f, cg(True, cache_dir=cache, verbose=False))
    (first,) = cache.glob("small-*.so")
    (meta_path,) = cache.glob("small-*.json")
    meta_path.unlink()  # force a rebuild of the same entry (as a concurrent build would)
    compiled(f, cg(True, cache_dir=cache, verbose=False))
    assert first.exists()  # young: another process may be about to load it
    old = _time.time() - 2 * codegen.STALE_AFTER
    os.utime(first, (old, old))
    meta_path.unlink()
    compiled(f, cg(True, cache_dir=cache, verbose=False))
    assert not first.exists() and len(list(cache.glob("small-*.so"))) == 2


def test_auto_skips_a_long_compilation_and_says_how_long(tmp_path, monkeypatch):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    monkeypatch.setattr(codegen, "AUTO_COMPILE_BUDGET", 1e-6)
    f = _small()
    with pytest.warns(RuntimeWarning, match=r"would take about \d+ s .* codegen on"):
        assert compiled(f, cg("auto", cache_dir=tmp_path)) is f
    assert compiled(f, cg(True, cache_dir=tmp_path, verbose=False)).class_name() == "External"
    # once it is in the cache, auto uses it whatever the budget
    assert compiled(f, cg("auto", cache_dir=tmp_path)).class_name() == "External"


def test_compile_messages_give_the_expected_time(tmp_path, capsys):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler")
    compiled(_small(), cg(True, cache_dir=tmp_path, verbose=True))
    assert re.search(r"about \d+\.\d s, once", capsys.readouterr().err)
