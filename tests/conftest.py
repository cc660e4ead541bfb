"""Shared pytest fixtures: where the executables are and how to run an input script."""
import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
BUILD = ROOT / "build"
ISPHDEM = BUILD / "isphdem"
LIGGGHTS = shutil.which("liggghts") or "/usr/bin/liggghts"

# A one-type granular contact law for small coupled test scenes (kn = kt = 1e6 dyn/cm).
GRANULAR_CONTACT = """pair_style gran model hooke/stiffness tangential history
pair_coeff * *
fix m_kn all property/global kn peratomtypepair 1 1e6
fix m_kt all property/global kt peratomtypepair 1 1e6
fix m_gn all property/global gamman peratomtypepair 1 1e3
fix m_gt all property/global gammat peratomtypepair 1 1e3
fix m_mu all property/global coefficientFriction peratomtypepair 1 0.5
"""

MPI_ENV = {
    "OMPI_ALLOW_RUN_AS_ROOT": "1",
    "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
    "OMPI_MCA_rmaps_base_oversubscribe": "1",
    "OMP_NUM_THREADS": "1",
}


def pytest_addoption(parser):
    parser.addoption("--full", action="store_true", default=False,
                     help="also run the long validation and stability runs")


def pytest_configure(config):
    config.addinivalue_line("markers", "full: long run, only with scripts/test --full")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--full"):
        return
    skip = pytest.mark.skip(reason="long run: use scripts/test --full")
    for item in items:
        if "full" in item.keywords:
            item.add_marker(skip)


def run_script(binary, script, cwd, np=1, variables=None, timeout=1800, check=True):
    """Run an input script with `binary` (isphdem or liggghts) on `np` ranks in `cwd`.

    Returns the CompletedProcess; the log is cwd/log.lammps-style file `log.run`.
    """
    cmd = [str(binary), "-in", str(script), "-log", "log.run", "-echo", "none"]
    for name, value in (variables or {}).items():
        cmd += ["-var", name, str(value)]
    if np > 1:
        cmd = ["mpirun", "-np", str(np)] + cmd
    env = dict(os.environ, **MPI_ENV)
    # errors="replace": LIGGGHTS ends an error with a random "tip of the day" that is not UTF-8.
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          errors="replace", timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n"
                             f"{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc


@pytest.fixture
def isphdem():
    assert ISPHDEM.exists(), "build/isphdem missing: run scripts/setup"
    return ISPHDEM


@pytest.fixture(scope="module")
def isphdem_module():
    assert ISPHDEM.exists(), "build/isphdem missing: run scripts/setup"
    return ISPHDEM
