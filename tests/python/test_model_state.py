"""Model, state, step and diagnostics (python/model_state.cpp): shapes, dtypes, views and
bad arguments."""
import gc

import numpy as np
import pytest

import sphcut


@pytest.fixture
def small(small_scene_dict):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    model = sphcut.Model(scene)
    return scene, model, sphcut.initial_state(model, scene)


def test_arrays_have_the_right_shapes_and_dtypes(small):
    _, model, state = small
    n = model.particle_count
    # 4^3 material particles and ceil(2.5 * 0.75) = 2 ghost layers: 8^3 particles in all.
    assert n == 8**3 and model.count(sphcut.ParticleKind.MATERIAL) == 64
    for name in ("displacement", "velocity", "acceleration", "previous_acceleration"):
        a = getattr(state, name)
        assert a.shape == (n, 3) and a.dtype == np.float64, name
    assert model.reference_positions.shape == (n, 3)
    assert model.reference_positions.dtype == np.float64
    assert model.kinds.shape == (n,) and model.kinds.dtype == np.uint8
    assert model.lattice_coords.shape == (n, 3) and model.lattice_coords.dtype == np.int32
    assert set(np.unique(model.kinds)) == {int(sphcut.ParticleKind.MATERIAL),
                                           int(sphcut.ParticleKind.GHOST)}
    assert len(model.state_particles) == 64


def test_displacement_and_velocity_are_writable_views(small):
    _, model, state = small
    d = state.displacement
    assert d.base is not None and d.flags.writeable and not d.flags.owndata
    p = model.index_of(1, 2, 3)
    d[p] = [0.5, -0.25, 1.0]
    # A second view sees the write: both are the state's own memory.
    assert np.array_equal(state.displacement[p], [0.5, -0.25, 1.0])
    assert np.shares_memory(state.displacement, state.displacement)
    assert sphcut.max_displacement(model, state) == pytest.approx(np.linalg.norm(d[p]))
    state.velocity[:] = 0.0
    assert not np.any(state.velocity)


def test_views_keep_their_owner_alive(small):
    _, model, _ = small
    d = sphcut.State(model).displacement
    k = sphcut.Model(sphcut.Scene.from_dict({"body": {"particles": [3, 3, 3], "spacing": 1.0}})).kinds
    gc.collect()
    assert d.sum() == 0.0 and k.shape == (7**3,)


def test_read_only_views_and_copies(small):
    _, model, state = small
    with pytest.raises(ValueError):
        model.kinds[0] = 2
    with pytest.raises(ValueError):
        model.reference_positions[0, 0] = 1.0
    a = state.acceleration
    a[:] = 1.0  # a copy: the state is untouched
    assert not np.any(state.acceleration)


def test_assigning_an_array_copies_it_in_and_marks_the_acceleration_stale(small):
    scene, model, state = small
    sphcut.step(model, state, scene.dt, scene.integrator)
    assert state.acceleration_valid
    new = np.zeros((model.particle_count, 3))
    state.displacement = new
    assert not state.acceleration_valid and state.history == 0
    new[0, 0] = 1.0
    assert state.displacement[0, 0] == 0.0


def test_step_matches_the_time_and_count(small):
    scene, model, state = small
    sphcut.step(model, state, scene.dt, scene.integrator, count=5)
    assert state.step == 5 and state.time == pytest.approx(0.05, rel=1e-12)
    assert sphcut.first_non_finite(model, state) is None
    # Gravity pulls the cube down: the free end sags.
    tip = model.index_of(3, 1, 1)
    assert state.displacement[tip, 2] < 0
    assert sphcut.kinetic_energy(model, state) > 0
    assert sphcut.displacement_gradient(model, state, tip).shape == (3, 3)


def test_copies_are_independent(small):
    scene, model, state = small
    twin = state.copy()
    sphcut.step(model, state, scene.dt, scene.integrator)
    assert twin.step == 0 and state.step == 1
    other = model.copy()
    assert other.particle_count == model.particle_count


def test_bad_arguments_raise(small):
    scene, model, state = small
    other = sphcut.Model(sphcut.Scene.from_dict({"body": {"particles": [3, 3, 3], "spacing": 1.0}}))
    with pytest.raises(ValueError, match="state has 512 particles, the model 343"):
        sphcut.step(other, state, 0.01)
    with pytest.raises(ValueError, match="dt = 0.000000: must be finite and > 0"):
        sphcut.step(model, state, 0.0)
    with pytest.raises(ValueError, match="must be >= 0"):
        sphcut.step(model, state, 0.01, count=-1)
    with pytest.raises(ValueError, match=r"State.displacement: shape \(3, 3\), expected \(512, 3\)"):
        state.displacement = np.zeros((3, 3))
    with pytest.raises(IndexError, match="outside the lattice"):
        model.index_of(9, 0, 0)
    with pytest.raises(IndexError, match="particle 100000 is outside"):
        sphcut.displacement_gradient(model, state, 100000)
    with pytest.raises(ValueError, match="is a ghost"):
        sphcut.displacement_gradient(model, state, model.index_of(-1, 0, 0))
    with pytest.raises(TypeError):
        sphcut.step(model, "not a state", 0.01)
