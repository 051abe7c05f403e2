"""Shared fixtures of the Python module's tests (docs/python.md).

CTest (tests/python/CMakeLists.txt) puts the built module first on PYTHONPATH and sets
SPHCUT_CLI (the `sphcut` program) and SPHCUT_SOURCE_DIR (the source tree).
"""
import os
import pathlib

import pytest

SOURCE_DIR = pathlib.Path(
    os.environ.get("SPHCUT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))


@pytest.fixture
def source_dir():
    return SOURCE_DIR


@pytest.fixture
def cli():
    path = os.environ.get("SPHCUT_CLI")
    if not path:
        pytest.skip("SPHCUT_CLI is not set (run the tests through ctest)")
    return path


@pytest.fixture
def vertical_cut_file():
    return SOURCE_DIR / "scenes" / "thesis_vertical_cut.json"


@pytest.fixture
def small_scene_dict():
    """A 4x4x4 cube clamped at -x, gravity down: builds and steps in milliseconds."""
    return {
        "name": "small",
        "material": {"youngs_modulus": 0.7, "poisson_ratio": 0.3, "relaxation_time": 0.2,
                     "density": 1.0},
        "body": {"particles": [4, 4, 4], "spacing": 0.25, "origin": [0, 0, 0]},
        "boundaries": {"-x": {"type": "fixed"}},
        "gravity": [0, 0, -0.1],
        "time": {"dt": 0.01, "steps": 20},
        "output": {"interval": 10},
    }
