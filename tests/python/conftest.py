"""Shared fixtures of the Python module's tests (run by ctest as `python3 -m pytest`).

ctest sets PYTHONPATH to the build folder holding the module, SHEARREV_BINARY to the CLI built
with it, SHEARREV_SOURCE_DIR and SHEARREV_SHARED_DIR; run by hand, the defaults below assume the
dev build tree (build/dev).
"""
import json
import math
import os
import pathlib
import subprocess

import pytest

SOURCE_DIR = pathlib.Path(os.environ.get("SHEARREV_SOURCE_DIR",
                                         pathlib.Path(__file__).resolve().parents[2]))
BINARY = pathlib.Path(os.environ.get("SHEARREV_BINARY",
                                     SOURCE_DIR / "build/dev/apps/shearrev/shearrev"))
SHARED_FORMATS = pathlib.Path(os.environ.get("SHEARREV_SHARED_DIR",
                                             SOURCE_DIR.parent / "shared")) / "data/formats"
EXAMPLE = SOURCE_DIR / "data/example/silica_reversal_2per_s.csv"
CONE_PROFILE = SOURCE_DIR / "calibration/ares_g2_cone25mm_0.1rad.toml"
DIRECT_PROFILE = SOURCE_DIR / "calibration/direct_stress_strain.toml"


def run_cli(*args, cwd=None):
    """Runs the shearrev CLI; returns the CompletedProcess (raises when it fails)."""
    done = subprocess.run([str(BINARY), *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, check=False)
    if done.returncode != 0:
        raise AssertionError(f"shearrev {' '.join(map(str, args))} failed: {done.stderr}")
    return done


def load_json(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def assert_same_json(actual, expected, rel=1e-12, where="$"):
    """Every key, string and bool equal; every number equal to `rel` (relative, with an
    absolute floor of rel for values near zero); None where the other is None."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict), f"{where}: {type(actual).__name__} is not a dict"
        assert sorted(actual) == sorted(expected), f"{where}: keys differ: " \
            f"{sorted(set(actual) ^ set(expected))}"
        for k in expected:
            assert_same_json(actual[k], expected[k], rel, f"{where}.{k}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), f"{where}: lengths"
        for i, (a, e) in enumerate(zip(actual, expected)):
            assert_same_json(a, e, rel, f"{where}[{i}]")
    elif isinstance(expected, bool) or expected is None or isinstance(expected, str):
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"
    else:
        assert isinstance(actual, (int, float)) and not isinstance(actual, bool), where
        assert math.isclose(actual, expected, rel_tol=rel, abs_tol=rel), \
            f"{where}: {actual!r} != {expected!r}"


def require_shared(path):
    """Skips when a real instrument file is missing, or fails when CI requires them."""
    if not path.exists():
        if os.environ.get("SHEARREV_REQUIRE_SHARED") == "1":
            pytest.fail(f"required shared file missing: {path}")
        pytest.skip(f"shared file not present: {path}")
