"""Runs (python/driver.cpp), and a cut scripted step by step in Python that reproduces
`sphcut run` bit for bit."""
import json
import subprocess

import numpy as np
import pytest

import sphcut

# The scalpel of scenes/thesis_vertical_cut.json crosses the cube from t = 0 to 1.3: by
# step 150 the cut is complete and the two pieces have started to separate (frames at 0,
# 50, 100 and 150 with its output interval 50).
STEPS = 150


def scripted_cut(scene, steps):
    """The loop of `sphcut run` (src/driver/run.cpp) written with the module's calls: a
    step, then the blade where its path is at the new time; once the path has ended the
    session is finished and the blade no longer tested. The organ surface is updated at
    the output frames, as the run's is."""
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    session = sphcut.CuttingSession(model, scene.cutting.settings)
    organ = sphcut.OrganSurface(scene.surface, model.spacing)
    path = scene.cutting.path
    finished = False
    organ.update(model, state)
    for n in range(1, steps + 1):
        sphcut.step(model, state, scene.dt, scene.integrator)
        if not finished:
            session.move_to(model, state, sphcut.pose_at(path, state.time))
            if state.time >= path.end_time:
                finished = True
                session.finish(model, state)
        if n % scene.output_interval == 0 or n == steps:
            organ.update(model, state)
    return model, state, session, organ


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    import os
    cli = os.environ.get("SPHCUT_CLI")
    if not cli:
        pytest.skip("SPHCUT_CLI is not set (run the tests through ctest)")
    from conftest import SOURCE_DIR
    out = tmp_path_factory.mktemp("cli")
    subprocess.run([cli, "run", str(SOURCE_DIR / "scenes" / "thesis_vertical_cut.json"),
                    "--steps", str(STEPS), "--out", str(out)], check=True, capture_output=True)
    return out


def test_scripted_cut_reproduces_the_cli_bit_for_bit(cli_run, vertical_cut_file, tmp_path):
    scene = sphcut.load_scene(vertical_cut_file)
    model, state, session, organ = scripted_cut(scene, STEPS)
    frame = f"{STEPS:06d}"
    # The particle frame holds every particle's position, displacement, velocity and kind,
    # each double in its shortest exact form: equal files are equal states, to the bit.
    sphcut.write_particles_vtu(tmp_path / "p.vtu", model, state)
    assert (tmp_path / "p.vtu").read_bytes() == (cli_run / f"particles_{frame}.vtu").read_bytes()
    sphcut.write_cut_surfaces_vtp(tmp_path / "c.vtp", session.surfaces)
    assert (tmp_path / "c.vtp").read_bytes() == (cli_run / f"cut_surfaces_{frame}.vtp").read_bytes()
    sphcut.write_mesh(tmp_path / "s.vtp", organ.mesh, "vtp")
    assert (tmp_path / "s.vtp").read_bytes() == (cli_run / f"surface_{frame}.vtp").read_bytes()
    # probes.csv: %.17g round-trips, so its last row is the probe particles' d exactly.
    header, *rows = (cli_run / "probes.csv").read_text().splitlines()
    last = [float(x) for x in rows[-1].split(",")]
    assert int(last[0]) == state.step and last[1] == state.time
    probes = [sphcut.nearest_material_particle(model, p.position) for p in scene.probes]
    assert last[2:] == list(state.displacement[probes].ravel())
    summary = json.loads((cli_run / "summary.json").read_text())
    assert summary["max_displacement"] == sphcut.max_displacement(model, state)
    assert summary["cutting"]["cut_surfaces"] == session.statistics.surfaces
    assert summary["cutting"]["hybrid_particles"] == model.count(sphcut.ParticleKind.HYBRID) > 0


def test_run_is_the_cli_run(cli_run, vertical_cut_file, tmp_path):
    scene = sphcut.load_scene(vertical_cut_file)
    calls = []
    summary = sphcut.run(scene, tmp_path, steps=STEPS, progress=lambda s, t: calls.append((s, t)))
    assert summary.status == sphcut.RunStatus.COMPLETED and summary.steps == STEPS
    assert calls[-1] == (STEPS, STEPS) and len(calls) == STEPS
    for name in (f"particles_{STEPS:06d}.vtu", "probes.csv", f"surface_{STEPS:06d}.vtp"):
        assert (tmp_path / name).read_bytes() == (cli_run / name).read_bytes(), name
    cli_summary = json.loads((cli_run / "summary.json").read_text())
    assert summary.max_displacement == cli_summary["max_displacement"]
    assert summary.cutting.pairs_severed == cli_summary["cutting"]["pairs_severed"]
    assert summary.surface.components == cli_summary["surface"]["components"]
    assert summary.frames == 4


def test_checkpoint_and_resume_continue_the_run(small_scene_dict, tmp_path):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    whole = sphcut.run(scene, tmp_path / "whole", steps=20)
    sphcut.run(scene, tmp_path / "part", steps=10, checkpoint_every=10)
    resumed = sphcut.resume(tmp_path / "part" / "checkpoint.bin", steps=20)
    assert resumed.resumed_from == 10 and resumed.steps == 20
    assert resumed.max_displacement == whole.max_displacement
    with pytest.raises(sphcut.CheckpointError, match="checkpoint"):
        (tmp_path / "bad.bin").write_bytes(b"not a checkpoint")
        sphcut.resume(tmp_path / "bad.bin")


def test_describe_is_sphcut_info(small_scene_dict):
    info = sphcut.describe(sphcut.Scene.from_dict(small_scene_dict))
    assert info.material_particles == 64 and info.ghost_particles == 8**3 - 64
    assert info.stability.dt_beeman > 0.01


def test_refused_runs_raise_the_cli_message(cli, small_scene_dict, tmp_path):
    small_scene_dict["time"]["dt"] = 1.0  # far above the stable limit
    file = tmp_path / "unstable.json"
    file.write_text(json.dumps(small_scene_dict))
    with pytest.raises(sphcut.RunError, match="is above the largest stable explicit step") as e:
        sphcut.run(sphcut.load_scene(file), tmp_path / "py")
    done = subprocess.run([cli, "run", str(file), "--out", str(tmp_path / "cli")],
                          capture_output=True, text=True)
    assert done.returncode == 2 and done.stderr.endswith(f"sphcut: {e.value}\n")
    with pytest.raises(ValueError, match="steps = -1"):
        sphcut.run(sphcut.load_scene(file), tmp_path / "py", steps=-1)


def test_an_exception_in_progress_stops_the_run(small_scene_dict, tmp_path):
    scene = sphcut.Scene.from_dict(small_scene_dict)

    def stop(step, total):
        if step == 3:
            raise KeyboardInterrupt  # what Ctrl-C raises in the callback's signal check

    with pytest.raises(KeyboardInterrupt):
        sphcut.run(scene, tmp_path, progress=stop)
    # The run stopped before its end: no summary was written.
    assert not (tmp_path / "summary.json").exists()
