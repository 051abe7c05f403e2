"""Scalpel, cut surfaces, cutting sessions and single cuts (python/cutting.cpp)."""
import numpy as np
import pytest

import sphcut


@pytest.fixture
def small(small_scene_dict):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    model = sphcut.Model(scene)
    return scene, model, sphcut.initial_state(model, scene)


def mid_plane_cut():
    """The plane x = 0.5 through the whole 4x4x4 cube of spacing 0.25 (and beyond)."""
    return sphcut.CutSurface(origin=[0.5, -1.0, -1.0], edge=[0, 0, 1], sweep=[0, 1, 0],
                             edge_length=3.0, sweep_length=3.0)


def test_pose_at_interpolates_a_path():
    path = sphcut.ScalpelPath([sphcut.ScalpelKeyframe(0.0, [0, 0, 0], [0, 0, 2]),
                               sphcut.ScalpelKeyframe(1.0, [1, 0, 0], [0, 0, 1])])
    path.validate(sphcut.Blade(1.0))
    pose = sphcut.pose_at(path, 0.5)
    assert np.allclose(pose.tip, [0.5, 0, 0]) and np.allclose(pose.edge, [0, 0, 1])
    assert path.end_time == 1.0


def test_cut_surface_geometry():
    s = mid_plane_cut()
    assert np.allclose(s.normal(), [-1, 0, 0])  # edge x sweep = z x y
    assert s.signed_distance([0.0, 0, 0]) == pytest.approx(0.5)
    assert s.corners().shape == (4, 3)
    swept = sphcut.sweep_rectangle(sphcut.BladePose([0, 0, 0], [0, 0, 1]),
                                   sphcut.BladePose([0, 1, 0], [0, 0, 1]), sphcut.Blade(2.0))
    assert swept.sweep_length == pytest.approx(1.0) and swept.edge_length == 2.0
    assert sphcut.sweep_rectangle(sphcut.BladePose([0, 0, 0], [0, 0, 1]),
                                  sphcut.BladePose([0, 0, 1], [0, 0, 1]), sphcut.Blade(2.0)) is None


def test_apply_cut_separates_the_cube_and_marks_the_topology_change(small):
    scene, model, state = small
    sphcut.step(model, state, scene.dt, scene.integrator)
    kinds = model.kinds  # a view: it shows the cut's new hybrids
    result = sphcut.apply_cut(model, state, mid_plane_cut())
    # Columns 1 and 2 (x = 0.375, 0.625) face each other across the plane.
    assert result.side_a > 0 and result.side_b > 0 and result.edit.pairs_severed > 0
    assert not state.acceleration_valid
    hybrids = model.count(sphcut.ParticleKind.HYBRID)
    assert hybrids == result.edit.hybrids_created > 0
    assert np.count_nonzero(kinds == int(sphcut.ParticleKind.HYBRID)) == hybrids
    assert model.severed_pair_count == result.edit.pairs_severed
    sphcut.step(model, state, scene.dt, scene.integrator, count=3)
    assert sphcut.first_non_finite(model, state) is None


def test_cutting_session_cuts_along_a_scripted_path(small):
    scene, model, state = small
    settings = sphcut.CuttingSettings(blade=sphcut.Blade(2.0))
    session = sphcut.CuttingSession(model, settings)
    session.prepare(model)
    path = sphcut.ScalpelPath([sphcut.ScalpelKeyframe(0.0, [0.5, -0.5, -0.5], [0, 0, 1]),
                               sphcut.ScalpelKeyframe(0.3, [0.5, 1.5, -0.5], [0, 0, 1])])
    changed = False
    while state.time < path.end_time:
        sphcut.step(model, state, scene.dt, scene.integrator)
        changed |= session.move_to(model, state, sphcut.pose_at(path, state.time))
    changed |= session.finish(model, state)
    assert changed and not session.blade_in_body
    assert session.statistics.surfaces == len(session.surfaces) > 0
    assert session.statistics.pairs_severed == model.severed_pair_count > 0


def test_bad_arguments_raise(small):
    _, model, state = small
    with pytest.raises(ValueError, match="blade.length"):
        sphcut.CuttingSession(model, sphcut.CuttingSettings(blade=sphcut.Blade(0.0)))
    with pytest.raises(ValueError, match="BladePose.edge"):
        sphcut.BladePose([0, 0, 0], [0, 0, 0])
    path = sphcut.ScalpelPath([sphcut.ScalpelKeyframe(1.0, [0, 0, 0], [0, 0, 1]),
                               sphcut.ScalpelKeyframe(0.5, [1, 0, 0], [0, 0, 1])])
    with pytest.raises(ValueError, match=r"path\[1\]\.time = 0\.5"):
        path.validate(sphcut.Blade(1.0))
    with pytest.raises(ValueError, match="no keyframes"):
        sphcut.pose_at(sphcut.ScalpelPath([]), 0.0)
    with pytest.raises(ValueError, match="orthogonal"):
        sphcut.CutSurface([0, 0, 0], [0, 0, 1], [0, 1, 1], 1.0, 1.0)
    other = sphcut.State(sphcut.Model(sphcut.Scene.from_dict({"body": {"particles": [3, 3, 3], "spacing": 1.0}})))
    with pytest.raises(ValueError, match="state has"):
        sphcut.apply_cut(model, other, mid_plane_cut())
