"""Scenes from files, JSON text and dicts (python/scene.cpp)."""
import json
import subprocess

import pytest

import sphcut


def test_load_scene_reads_the_file_and_keeps_its_text(vertical_cut_file):
    scene = sphcut.load_scene(vertical_cut_file)
    assert scene.name == "thesis_vertical_cut"
    assert scene.dt == 0.01
    assert scene.steps == 3000
    assert scene.body.counts == [9, 9, 9]
    assert scene.material.poisson_ratio == 0.3
    assert scene.text == vertical_cut_file.read_text()
    assert scene.cutting is not None and scene.surface is not None
    assert [p.name for p in scene.probes][:2] == ["center", "top_center"]


def test_dict_round_trip_gives_the_same_scene(vertical_cut_file):
    scene = sphcut.load_scene(vertical_cut_file)
    again = sphcut.Scene.from_dict(scene.to_dict())
    assert again.to_dict() == scene.to_dict()
    assert again.material.poisson_ratio == scene.material.poisson_ratio
    assert again.cutting.path.end_time == scene.cutting.path.end_time == 1.3


def test_parse_scene_and_default_scene():
    assert sphcut.default_scene().name == "thesis_vertical_cut"
    scene = sphcut.parse_scene('{"name": "tiny", "body": {"particles": [3, 3, 3], "spacing": 1.0}}')
    assert scene.name == "tiny" and scene.cutting is None and scene.surface is None


def test_bad_scene_raises_scene_error_naming_key_and_value(small_scene_dict):
    small_scene_dict["material"]["poisson_ratio"] = 0.5
    with pytest.raises(sphcut.SceneError, match=r"material\.poisson_ratio = 0\.5"):
        sphcut.Scene.from_dict(small_scene_dict)
    # A SceneError is a ValueError: a bad scene is a bad value.
    with pytest.raises(ValueError):
        sphcut.parse_scene('{"body": {"particles": [0, 3, 3]}}')
    with pytest.raises(sphcut.SceneError, match="scene: malformed JSON"):
        sphcut.parse_scene("not json")


def test_missing_file_names_the_file(tmp_path):
    missing = tmp_path / "missing.json"
    with pytest.raises(sphcut.SceneError, match="scene .*missing.json: cannot open the file"):
        sphcut.load_scene(missing)


def test_scene_errors_carry_the_messages_the_cli_prints(cli, tmp_path, small_scene_dict):
    small_scene_dict["time"]["dt"] = -1
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(small_scene_dict))
    with pytest.raises(sphcut.SceneError) as error:
        sphcut.load_scene(bad)
    done = subprocess.run([cli, "info", str(bad)], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stderr == f"sphcut: {error.value}\n"


def test_material_model_key(small_scene_dict):
    small_scene_dict["operator"] = "variational"
    small_scene_dict["material"]["model"] = "neo_hookean"
    assert sphcut.Scene.from_dict(small_scene_dict).material.model == sphcut.MaterialModel.NEO_HOOKEAN
    small_scene_dict["material"]["model"] = "hyper"
    with pytest.raises(sphcut.SceneError, match=r'material\.model = "hyper"'):
        sphcut.Scene.from_dict(small_scene_dict)
