"""``pip install .`` into a fresh venv outside the checkout: the scenarios come along."""

from __future__ import annotations

import os
import shutil
import subprocess
import sysconfig
import venv
from pathlib import Path

import pytest

from common.scenario_files import scenario_names

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("common", "workers", "coordinator", "viewer")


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
    """A fresh venv (deps reused from this one, no index) runs `locoman scenario list`: the
    paper's two scenes and the zoo, as in the checkout."""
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
    where = subprocess.run(
        [python, "-c", "import common; print(common.__file__)"],
        capture_output=True,
        text=True,
        env=env,
        cwd=tmp_path,
        check=True,
    ).stdout.strip()
    assert where.startswith(str(env_dir)), where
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
