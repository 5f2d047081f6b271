"""A wheel built from the repository works outside the checkout: installed into a fresh
virtual environment, its ``mjtrack`` runs, renders, reproduces and compares from a folder that
is not the checkout, with the bundled scenarios and models found as package data."""

import json
import os
import re
import site
import subprocess
import sys
import zipfile

import pytest
from conftest import ROOT

# One worker builds the wheel and its venv once; the first use of the installed package
# compiles scp's kernels (about a minute of CPU), so the module starts first.
pytestmark = [pytest.mark.long, pytest.mark.xdist_group("wheel")]


def run(command, cwd, env):
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, (command, done.stderr[-2000:])
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The wheel, and a venv holding it alone; its dependencies come from this interpreter's
    site-packages through a .pth line (which adds their folder to sys.path but runs none of
    the .pth files there, so this checkout's editable install stays out)."""
    build = tmp_path_factory.mktemp("wheel")
    built = run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-v",
                 "-w", str(build), str(ROOT)], ROOT, os.environ)
    wheel = next(build.glob("mjtrack-*.whl"))
    venv = build / "venv"
    run([sys._base_executable, "-m", "venv", str(venv)], build, os.environ)
    python = venv / "bin" / "python"
    purelib = run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                  build, os.environ).stdout.strip()
    with open(os.path.join(purelib, "dependencies.pth"), "w") as handle:
        handle.write("\n".join(site.getsitepackages()) + "\n")
    run([str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        build, os.environ)
    env = {key: value for key, value in os.environ.items() if key != "PYTHONPATH"}
    return wheel, venv, env, built.stdout + built.stderr


def test_building_the_wheel_prints_no_setuptools_warning(installed):
    """The configuration is one setuptools accepts as it is: no deprecated licence table, no
    package folder left out of ``packages`` (each printed a warning on every install)."""
    *_, output = installed
    assert not re.search(r"Setuptools\w*Warning|would be ignored", output), output[-3000:]


def test_the_wheel_carries_the_scenarios_the_models_and_the_licence(installed):
    wheel, *_ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    bundled = {path.relative_to(ROOT / "mjtrack").as_posix()
               for path in (ROOT / "mjtrack" / "scenarios").glob("*.yaml")}
    models = {path.relative_to(ROOT / "models").as_posix() for path in (ROOT / "models").rglob(
        "*.xml")}
    assert {f"mjtrack/{name}" for name in bundled} <= names
    assert {f"mjtrack/mjcf/{name}" for name in models} <= names
    assert any(name.endswith(".dist-info/licenses/LICENSE") for name in names)


def test_the_installed_package_runs_every_command_from_another_folder(installed,
                                                                      tmp_path):
    _, venv, env, _ = installed
    mjtrack = str(venv / "bin" / "mjtrack")
    where = run([str(venv / "bin" / "python"), "-c", "import mjtrack; print(mjtrack.__file__)"],
                tmp_path, env).stdout.strip()
    assert where.startswith(str(venv)) and not where.startswith(str(ROOT))
    listed = run([mjtrack, "scenarios"], tmp_path, env).stdout
    assert "paper-exp1" in listed and "paper-exp2" in listed
    run([mjtrack, "run", "paper-exp1", "--steps", "3", "--out", "log", "--quiet"], tmp_path, env)
    assert json.loads((tmp_path / "log" / "summary.json").read_text())["steps"] == 3
    run([mjtrack, "render", "log", "--size", "64x48", "--fps", "5", "--quiet"], tmp_path, env)
    assert (tmp_path / "log.mp4").stat().st_size > 0
    run([mjtrack, "reproduce", "exp2", "--seeds", "1", "--steps", "2", "--workers", "1",
         "--out", "reproduced", "--quiet"], tmp_path, env)
    assert "exp2" in json.loads((tmp_path / "reproduced" / "summary.json").read_text())
    run([mjtrack, "compare", "paper-exp1", "--arm", "still=--controller hold", "--seeds", "1",
         "--steps", "2", "--workers", "1", "--out", "compared", "--quiet"], tmp_path, env)
    compared = json.loads((tmp_path / "compared" / "compare.json").read_text())
    assert compared["meta"]["versions"]["git"] is None
    assert set(compared["paper-exp1"]) == {"still"}
