"""Compiled-function cache: equal results, file reuse, fallback without gcc."""

import casadi as ca
import numpy as np
import pytest

from locoman.common.robot import compiled
from locoman.common.robot.cache import cached_path


def small_function():
    x = ca.SX.sym("x", 3)
    y = ca.SX.sym("y")
    return ca.Function("small_fn", [x, y], [ca.sin(x) * y, ca.sumsqr(x)], ["x", "y"], ["a", "b"])


def test_compiled_equals_original_and_is_reused(tmp_path):
    """The compiled function equals the original, and a second call reuses the .so."""
    fn = small_function()
    c1 = compiled(fn, cache_dir=tmp_path)
    so = cached_path(fn, tmp_path)
    assert so.exists()
    x = np.array([0.1, -0.2, 0.3])
    for got, ref in zip(c1(x, 2.0), fn(x, 2.0), strict=True):
        assert np.allclose(np.array(got), np.array(ref), atol=1e-15)
    mtime = so.stat().st_mtime_ns
    c2 = compiled(fn, cache_dir=tmp_path)
    assert so.stat().st_mtime_ns == mtime
    assert [p for p in tmp_path.iterdir()] == [so]  # no temp files left behind
    assert np.allclose(np.array(c2(x, 2.0)[0]), np.array(fn(x, 2.0)[0]))
    assert c2.name_in() == fn.name_in()


def test_env_var_sets_cache_dir(tmp_path, monkeypatch):
    """LOCOMAN_CACHE_DIR chooses the default cache directory."""
    monkeypatch.setenv("LOCOMAN_CACHE_DIR", str(tmp_path / "c"))
    assert cached_path(small_function()).parent == tmp_path / "c"


def test_fallback_without_compiler(tmp_path, monkeypatch):
    """With no compiler the interpreted function comes back (with a warning)."""
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    fn = small_function()
    with pytest.warns(RuntimeWarning, match="compiler"):
        out = compiled(fn, cache_dir=tmp_path)
    assert out is fn
