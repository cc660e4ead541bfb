"""DEM-only scripts give exactly what the standalone `liggghts` binary gives (DESIGN.md).

Every standalone script in liggghts_inputs/ (and the DEM case cases/dem_mound) runs, in a small
variant, through /usr/bin/liggghts and build/isphdem at 1 and 2 MPI ranks, each in its own copy of
the script's folder (scripts/compare_standalone). Required identical: the log without its timing
lines (thermo output printed with %.15g, prints, warnings, neighbour statistics) and every dump
and text output file the run writes. Both binaries run the same libliggghts, so any difference
means isphdem's start-up (style registration, MPI set-up) changed LIGGGHTS's behaviour.
"""
import importlib.machinery
import importlib.util
import pathlib

import pytest

from conftest import ISPHDEM, LIGGGHTS, ROOT

def _load_compare_standalone():
    """scripts/compare_standalone is a script without .py: load it as a module."""
    path = str(ROOT / "scripts" / "compare_standalone")
    loader = importlib.machinery.SourceFileLoader("compare_standalone", path)
    spec = importlib.util.spec_from_loader("compare_standalone", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


compare_standalone = _load_compare_standalone()

INPUTS = ROOT / "liggghts_inputs"

# A tiny mound: ~600 grains inserted, a few thousand steps; enough for the grains to land,
# collide and be trimmed, not to settle (settling is test_dem_mound.py's business).
TINY_MOUND = dict(mound_height=1.5, crest_width=2, flume_length=10, mound_x0=2, phi_insert=0.3,
                  settle_chunk=5000, settle_max=2, rest_steps=1000, poro_margin=0.25)
SMALL_CAISSON = dict(caisson_h=3, caisson_b=2.5, drop_steps=20000)

# script -> variables of its small variant. Every standalone script of liggghts_inputs/ must be
# listed (test_every_standalone_script_is_compared), includes are exercised through them.
SCRIPTS = {
    "liggghts_inputs/pack_mound.in": TINY_MOUND,
    "liggghts_inputs/drop_caisson.in": SMALL_CAISSON,
    "liggghts_inputs/collide_pair.in": {},
    "liggghts_inputs/push_on_grains.in": {},
    "cases/dem_mound/in.dem_mound": dict(TINY_MOUND, frame_every=2000),
}


def _is_standalone(path):
    """A script that makes its own box (as opposed to an include such as material_rubble.in)."""
    text = path.read_text()
    return any(f"\n{cmd}" in "\n" + text for cmd in ("create_box", "read_restart", "read_data"))


def _binaries():
    assert ISPHDEM.exists(), "build/isphdem missing: run scripts/setup"
    assert pathlib.Path(LIGGGHTS).exists(), "standalone liggghts missing (Debian package liggghts)"


def test_every_standalone_script_is_compared():
    standalone = sorted(str(p.relative_to(ROOT)) for p in INPUTS.glob("*.in") if _is_standalone(p))
    assert standalone, "no standalone scripts found in liggghts_inputs/"
    missing = [s for s in standalone if s not in SCRIPTS]
    assert not missing, f"add a small variant of {missing} to SCRIPTS"


@pytest.mark.parametrize("np", [1, 2])
@pytest.mark.parametrize("script", sorted(SCRIPTS))
def test_identical_to_standalone_liggghts(script, np, tmp_path):
    _binaries()
    result = compare_standalone.compare(ROOT / script, np, SCRIPTS[script], workroot=tmp_path,
                                        keep=True, timeout=600)
    print(result.message)
    assert result.identical, result.message
    # a comparison of nothing proves nothing: both runs wrote a dump and the thermo ran
    assert any(kind == "dump" for _, kind in result.compared_files), result.message
    log = compare_standalone.filtered_log(result.runs[1].folder / compare_standalone.LOG)
    assert any(line.lstrip().startswith("Step") for line in log)


def test_multisphere_caisson_identical_on_one_rank(tmp_path):
    _binaries()
    variables = dict(SMALL_CAISSON, caisson_body="multisphere", caisson_ntry=20000)
    result = compare_standalone.compare(INPUTS / "drop_caisson.in", 1, variables,
                                        workroot=tmp_path, timeout=600)
    print(result.message)
    assert result.identical, result.message


def test_comparison_detects_a_difference(tmp_path):
    """The comparator itself: two runs that differ (drop height) must be reported as different."""
    _binaries()
    script = INPUTS / "drop_caisson.in"
    runs = [compare_standalone.run_one(ISPHDEM, script, tmp_path / "a", 1,
                                       dict(SMALL_CAISSON, drop_steps=2000)),
            compare_standalone.run_one(ISPHDEM, script, tmp_path / "b", 1,
                                       dict(SMALL_CAISSON, drop_steps=2000, drop_gap=0.6))]
    result = compare_standalone._compare_runs(runs, ["a", "b"])
    assert not result.identical
    assert "differ" in result.message
    # and identical runs (twice the same binary) compare equal, timing lines notwithstanding
    again = compare_standalone.run_one(ISPHDEM, script, tmp_path / "c", 1,
                                       dict(SMALL_CAISSON, drop_steps=2000))
    assert compare_standalone._compare_runs([runs[0], again], ["a", "c"]).identical
