"""The implicit solver's settings and report (python/solver.cpp, docs/implicit.md)."""
import pytest

import sphcut


def test_solver_settings_defaults_and_ranges():
    s = sphcut.SolverSettings()
    assert s.method == sphcut.KrylovMethod.AUTO
    assert s.tolerance == 1e-8 and s.max_iterations == 500
    assert s.preconditioner == sphcut.PreconditionerKind.BLOCK_JACOBI
    with pytest.raises(ValueError, match=r"tolerance = .*\[1e-14, 1\)"):
        sphcut.SolverSettings(tolerance=2.0)
    with pytest.raises(ValueError, match=r"max_iterations = 0"):
        sphcut.SolverSettings(max_iterations=0)
    assert sphcut.SolverSettings.__doc__ and sphcut.PreconditionerKind.__doc__


def test_scene_solver_keys_reach_the_integrator_settings(small_scene_dict):
    small_scene_dict["time"].update({
        "integrator": "newmark",
        "solver": {"method": "cg", "tolerance": 1e-9, "max_iterations": 50,
                   "preconditioner": "incomplete_cholesky"}})
    scene = sphcut.Scene.from_dict(small_scene_dict)
    solver = scene.integrator.solver
    assert scene.integrator.kind == sphcut.IntegratorKind.NEWMARK
    assert solver.method == sphcut.KrylovMethod.CG
    assert solver.tolerance == 1e-9 and solver.max_iterations == 50
    assert solver.preconditioner == sphcut.PreconditionerKind.INCOMPLETE_CHOLESKY
    small_scene_dict["time"]["solver"]["preconditioner"] = "ilu"
    with pytest.raises(sphcut.SceneError, match=r"time\.solver\.preconditioner"):
        sphcut.Scene.from_dict(small_scene_dict)


@pytest.mark.parametrize("preconditioner", list(sphcut.PreconditionerKind.__members__.values()))
def test_implicit_step_reports_its_solve(small_scene_dict, preconditioner):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    model = sphcut.Model(scene)
    settings = sphcut.IntegratorSettings(sphcut.IntegratorKind.BACKWARD_EULER)
    settings.solver = sphcut.SolverSettings(tolerance=1e-10, preconditioner=preconditioner)
    state = sphcut.State(model)
    sphcut.step(model, state, 0.5, settings, count=3)  # far above the explicit limit
    report = state.solve
    assert report.converged and report.residual <= 1e-10
    assert report.method == sphcut.KrylovMethod.CG  # the variational default is symmetric
    assert report.preconditioner == preconditioner
    assert report.iterations >= 1
    # The same steps with block Jacobi reach the same state within the tolerance.
    reference = sphcut.State(model)
    settings.solver = sphcut.SolverSettings(tolerance=1e-10)
    sphcut.step(model, reference, 0.5, settings, count=3)
    import numpy as np
    scale = np.abs(reference.displacement).max()
    # 1e-10 relative residual per step, condition number ~1e3 at this beta: 1e-6 of the motion.
    assert np.abs(state.displacement - reference.displacement).max() <= 1e-6 * scale
