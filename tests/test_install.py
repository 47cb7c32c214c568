"""``pip install .`` into a fresh venv outside the checkout: one ``locoman`` package, the
scenarios come along."""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import tomllib
import venv
from pathlib import Path

import pytest

from locoman.common.scenario_files import scenario_names

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("locoman", "common", "workers", "coordinator", "viewer")


def _copy_sources(dest: Path) -> Path:
    """The files ``pip install .`` needs, copied (so no build output lands in the checkout)."""
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in PACKAGES:
        shutil.copytree(ROOT / name, dest / name, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, dest / name)
    return dest


@pytest.mark.slow
def test_pip_install_outside_the_checkout_lists_the_shipped_scenes(tmp_path):
    """A fresh venv (deps reused from this one, no index): ``import locoman`` gives its
    version, no top-level ``common`` (or workers, coordinator, viewer) is installed, and
    `locoman scenario list` shows the paper's two scenes and the zoo, as in the checkout."""
    src = _copy_sources(tmp_path / "src")
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    python = env_dir / "bin" / "python"
    site = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    # the dependencies (numpy, casadi, zenoh, ...) of this environment, without its own
    # (editable) locoman: a plain path line, so that directory's .pth files are not run
    Path(site, "_deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LOCOMAN_SCENARIOS")}
    pip = [python, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
    subprocess.run([*pip, "--no-index", str(src)], check=True, env=env, cwd=tmp_path, timeout=300)
    shutil.rmtree(src)  # the installed copy must stand on its own
    probe = (
        "import importlib.util as u, locoman, locoman.common.scenario as s; "
        "print(locoman.__version__, s.__file__, "
        "[n for n in ('common', 'workers', 'coordinator', 'viewer') if u.find_spec(n)])"
    )
    version, where, top_level = subprocess.run(
        [python, "-c", probe], capture_output=True, text=True, env=env, cwd=tmp_path, check=True
    ).stdout.split(" ", 2)
    assert version == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert where.startswith(str(env_dir)), where
    assert top_level.strip() == "[]", f"top-level modules installed: {top_level}"
    out = subprocess.run(
        [env_dir / "bin" / "locoman", "scenario", "list"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    listed = [line.split()[0] for line in out.stdout.splitlines()]
    assert listed == scenario_names() and {"scenario1", "scenario2"} <= set(listed)
    assert str(ROOT) not in out.stdout + out.stderr


def test_every_package_folder_is_installed():
    """pyproject's package list names every folder with an ``__init__.py`` (as
    ``locoman.<path>``), so nothing is left out of the wheel."""
    listed = set(
        tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]
    )
    found = {"locoman"} | {
        "locoman." + ".".join(p.parent.relative_to(ROOT).parts)
        for name in PACKAGES[1:]
        for p in (ROOT / name).rglob("__init__.py")
    }
    assert listed == found, f"missing {sorted(found - listed)}, stale {sorted(listed - found)}"
