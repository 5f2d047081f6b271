"""The compiled QP binding refuses an osqp or daqp whose C structs it does not know, and the
series it accepts are the ones pyproject.toml bounds."""

import tomllib

import pytest
from conftest import ROOT
from mjtrack.controllers import qp_kernel
from packaging.requirements import Requirement


def versions(**installed):
    return lambda package: installed[package]


@pytest.mark.parametrize("installed", [{"osqp": "1.2.0", "daqp": "0.11.0"},
                                       {"osqp": "0.6.7", "daqp": "0.11.0"},
                                       {"osqp": "1.1.3", "daqp": "0.12.1"}])
def test_a_release_outside_the_series_is_refused_naming_it(installed):
    with pytest.raises(ImportError) as refused:
        qp_kernel.check_versions(versions(**installed))
    bad = next(name for name, series in qp_kernel.SERIES.items()
               if not installed[name].startswith(series))
    assert f"{bad} {installed[bad]} is installed" in str(refused.value)


def test_the_series_accepted_are_those_pyproject_bounds():
    """Each series' first release is inside the bounds, the next minor series outside."""
    qp_kernel.check_versions(versions(osqp="1.0.0", daqp="0.11.0"))
    qp_kernel.check_versions(versions(osqp="1.1.3", daqp="0.11.9"))
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    bounds = {requirement.name: requirement.specifier for requirement in
              map(Requirement, project["dependencies"]) if requirement.name in qp_kernel.SERIES}
    for package, series in qp_kernel.SERIES.items():
        assert all(f"{prefix}0" in bounds[package] for prefix in series)
        major, minor, _ = series[-1].split(".")
        assert f"{major}.{int(minor) + 1}.0" not in bounds[package]
