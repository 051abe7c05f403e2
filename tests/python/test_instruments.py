"""Clamps and instruments (python/instruments.cpp): regions, motions, the clamped step and
its reaction, the probe, the grasper and the pressing scalpel, and a scripted probe run
that reproduces `sphcut run`'s instruments.csv bit for bit."""
import csv
import math

import numpy as np
import pytest

import sphcut


def block(**extra):
    """A 6 x 6 x 4 block of spacing 0.1 (top layer at z = 0.35), E = 1, on no bed."""
    d = {
        "name": "block",
        "material": {"youngs_modulus": 1.0, "poisson_ratio": 0.3, "relaxation_time": 0.05,
                     "density": 1.0},
        "body": {"particles": [6, 6, 4], "spacing": 0.1},
        "time": {"dt": 0.01, "steps": 200},
        "output": {"interval": 0},
    }
    d.update(extra)
    return d


def test_regions_and_clamp_reaction_carries_the_weight():
    scene = sphcut.Scene.from_dict(block(gravity=[0, 0, -0.05]))
    model = sphcut.Model(scene)
    bed = sphcut.particles_in_half_space(model, [0, 0, 0.1], [0, 0, 1])
    assert bed.dtype == np.int32 and bed.shape == (36,)  # sphcut::Index
    assert np.array_equal(sphcut.particles_in_box(model, [0, 0, 0], [1, 1, 0.1]), bed)
    assert sphcut.particles_in_sphere(model, [0.05, 0.05, 0.05], 0.01).tolist() == [bed[0]]
    clamp = sphcut.Clamp(model, "bed", bed, sphcut.PrescribedMotion.constant([0, 0, 0]))
    state = sphcut.initial_state(model, scene)
    work = sphcut.ClampWorkspace()
    # Settled after 40 time units (the slowest mode is about 1 time unit; T = 0.05 damps it
    # at about T w^2 = 2 per time unit).
    sphcut.step_with_clamps(model, [clamp], state, scene.dt, scene.integrator, work, count=4000)
    f = sphcut.clamp_reaction(model, clamp, state)
    assert f.shape == (3,) and f.dtype == np.float64
    weight = model.count(sphcut.ParticleKind.MATERIAL) * model.particle_mass * 0.05
    # In equilibrium the bed carries the whole weight; 1 % covers what is left of the sway.
    assert f[2] == pytest.approx(-weight, rel=0.01)
    assert np.all(state.displacement[bed] == 0)


def test_motions_and_bad_arguments():
    lift = sphcut.PrescribedMotion.affine([(0, np.zeros((3, 3)), [0, 0, 0]),
                                           (1, np.zeros((3, 3)), [0, 0, 0.2])])
    assert lift.displacement([0, 0, 0], 0.5).tolist() == [0, 0, 0.1]
    turn = sphcut.PrescribedMotion.rigid([(0, [0, 0, 0], [0, 0, 0]),
                                          (1, [0, 0, 0], [0, 0, math.pi / 2])])
    assert turn.displacement([1, 0, 0], 1) == pytest.approx([-1, 1, 0])
    path = sphcut.PrescribedMotion.translation([(0, [0, 0, 0]), (2, [0, 0, -0.1])])
    assert path.displacement([5, 5, 5], 1).tolist() == [0, 0, -0.05]
    with pytest.raises(ValueError, match="keyframe 1 time does not increase"):
        sphcut.PrescribedMotion.translation([(1, [0, 0, 0]), (0, [0, 0, 0])])
    with pytest.raises(ValueError, match="radius > 0"):
        sphcut.BluntProbe(sphcut.Capsule.sphere([0, 0, 0], 0), path)
    with pytest.raises(ValueError, match="opens before it closes"):
        sphcut.Grasper(sphcut.Capsule.sphere([0, 0, 0], 1), path, 2, 1)
    model = sphcut.Model(sphcut.Scene.from_dict(block()))
    with pytest.raises(ValueError, match="is not a particle with state"):
        sphcut.Clamp(model, "bad", [0], sphcut.PrescribedMotion())
    with pytest.raises(ValueError, match="force_threshold = 0"):
        sphcut.PenetrationSettings([0, 0, -1], 0)


def probe_loop(model, state, probe, clamps, dt, steps):
    work = sphcut.ClampWorkspace()
    forces = []
    for _ in range(steps):
        probe.update(model, state, state.time + dt)
        if probe.changed:
            work.invalidate()
        sphcut.step_with_clamps(model, clamps + [probe.held], state, dt, workspace=work)
        probe.after_step(model, state)
        if probe.changed:
            work.invalidate()
        forces.append(probe.reaction(model, state))
    return np.array(forces)


def probe_scene():
    """The block on a clamped bed with a ball probe pushed 0.06 into it over 2 time units."""
    bed = {"half_space": {"point": [0, 0, 0.1], "normal": [0, 0, 1]}}
    ball = {"name": "ball", "type": "probe",
            "sphere": {"centre": [0.25, 0.25, 0.45], "radius": 0.09},
            "path": [{"time": 0, "translate": [0, 0, 0]},
                     {"time": 2, "translate": [0, 0, -0.06]}]}
    return block(clamps=[{"name": "bed", "region": bed}], instruments=[ball])


def test_probe_force_grows_with_depth_and_reproduces_the_run(tmp_path):
    """The probe of a scene pushed into the block, scripted here and run by sphcut.run:
    the same forces to the bit."""
    d = probe_scene()
    scene = sphcut.Scene.from_dict(d)
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    bed = sphcut.Clamp(model, "bed", sphcut.particles_in_half_space(model, [0, 0, 0.1], [0, 0, 1]))
    probe = sphcut.BluntProbe(sphcut.Capsule.sphere([0.25, 0.25, 0.45], 0.09),
                              sphcut.PrescribedMotion.translation([(0, [0, 0, 0]),
                                                                   (2, [0, 0, -0.06])]))
    forces = probe_loop(model, state, probe, [bed], scene.dt, 200)
    assert forces.shape == (200, 3)
    assert forces[20, 2] == 0  # t = 0.21: not in contact yet (contact from t = 1/3)
    assert 0 < forces[100, 2] < forces[199, 2]  # pushed up, more the deeper
    summary = sphcut.run(scene, str(tmp_path / "run"), threads=1)
    assert summary.instruments[0].name == "ball"
    with open(tmp_path / "run" / "instruments.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["instrument"] == "ball"]
    assert len(rows) == 201
    ran = np.array([[float(r["fx"]), float(r["fy"]), float(r["fz"])] for r in rows[1:]])
    assert np.array_equal(ran, forces)
    assert np.array_equal(summary.instruments[0].force, forces[-1])


def test_scene_clamps_and_instruments_are_what_the_run_steps(tmp_path):
    """A scene's clamps and instruments as Python sees them, built into a Clamp and a probe,
    step exactly as sphcut.run does."""
    scene = sphcut.Scene.from_dict(probe_scene())
    assert [c.name for c in scene.clamps] == ["bed"]
    region = scene.clamps[0].region["half_space"]
    assert region["point"].tolist() == [0, 0, 0.1] and region["normal"].tolist() == [0, 0, 1]
    assert scene.clamps[0].motion.displacement([1, 2, 3], 5).tolist() == [0, 0, 0]
    (ball,) = scene.instruments
    assert ball.name == "ball" and ball.kind == sphcut.InstrumentKind.PROBE
    assert ball.shape.radius == 0.09 and ball.shape.a.tolist() == [0.25, 0.25, 0.45]
    assert scene.cutting is None
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    bed = scene.clamps[0].clamp(model)
    assert bed.particles.shape == (36,)
    forces = probe_loop(model, state, ball.make(), [bed], scene.dt, 200)
    sphcut.run(scene, str(tmp_path / "run"), threads=1)
    with open(tmp_path / "run" / "instruments.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["instrument"] == "ball"]
    ran = np.array([[float(r["fx"]), float(r["fy"]), float(r["fz"])] for r in rows[1:]])
    assert np.array_equal(ran, forces)


def test_implicit_step_with_clamps_carries_the_weight():
    """Clamps with an implicit integrator (their rows eliminated): backward Euler at 10x the
    explicit example's dt settles the block on its bed, which then carries its weight."""
    d = block(gravity=[0, 0, -0.05])
    d["time"] = {"dt": 0.1, "steps": 400, "integrator": "backward_euler",
                 "solver": {"tolerance": 1e-10}}
    scene = sphcut.Scene.from_dict(d)
    model = sphcut.Model(scene)
    bed = sphcut.Clamp(model, "bed", sphcut.particles_in_half_space(model, [0, 0, 0.1], [0, 0, 1]))
    state = sphcut.initial_state(model, scene)
    work = sphcut.ClampWorkspace()
    sphcut.step_with_clamps(model, [bed], state, scene.dt, scene.integrator, work, count=400)
    weight = model.count(sphcut.ParticleKind.MATERIAL) * model.particle_mass * 0.05
    # 40 time units: backward Euler's numerical damping (relaxation time T + dt) has removed
    # the sway; 1 % as in the explicit case above.
    assert sphcut.clamp_reaction(model, bed, state)[2] == pytest.approx(-weight, rel=0.01)
    assert np.all(state.displacement[bed.particles] == 0)


def test_grasper_lifts_what_it_closes_on():
    scene = sphcut.Scene.from_dict(block())
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    jaws = sphcut.Grasper(sphcut.Capsule.sphere([0.55, 0.55, 0.35], 0.06),
                          sphcut.PrescribedMotion.translation([(0, [0, 0, 0]), (1, [0, 0, 0.05])]),
                          close_time=0)
    work = sphcut.ClampWorkspace()
    for _ in range(120):
        jaws.update(model, state, state.time + scene.dt)
        if jaws.changed:
            work.invalidate()
        sphcut.step_with_clamps(model, [jaws.held], state, scene.dt, workspace=work)
    held = jaws.held.particles
    assert jaws.closed and held.size == 1
    # Moved with the jaws (to round-off: the held displacement is set, not integrated).
    assert state.displacement[held[0]] == pytest.approx([0, 0, 0.05], abs=1e-15)
    assert jaws.reaction(model, state).shape == (3,)
