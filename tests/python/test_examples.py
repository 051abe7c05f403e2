"""The examples of examples/python/ run (shortened) and write what they promise."""
import importlib.util

import pytest


def load_example(source_dir, name):
    spec = importlib.util.spec_from_file_location(name, source_dir / "examples" / "python" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_poisson_gap_study_writes_its_plot(source_dir, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    study = load_example(source_dir, "poisson_gap_study")
    # Two ratios and 150 steps: the scalpel has crossed the cube by t = 1.3.
    out = tmp_path / "gap.png"
    assert study.main(["--nu", "0.0", "0.4", "--steps", "150", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = [line.split() for line in capsys.readouterr().out.splitlines()[1:3]]
    assert [float(r[0]) for r in rows] == [0.0, 0.4]
    # The cut is through: the mid-plane's 81 particles on each side became hybrids, and the
    # gap has opened beyond the prestretch's 0.1 dx = 0.025.
    assert all(int(r[2]) == 162 and float(r[3]) > 0.025 for r in rows)
