"""Output files (python/io.cpp): what the module writes is what the library writes."""
import pytest

import sphcut


@pytest.fixture
def cube(small_scene_dict):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    model = sphcut.Model(scene)
    state = sphcut.initial_state(model, scene)
    sphcut.step(model, state, scene.dt, scene.integrator, count=3)
    return model, state


def test_particles_vtu(cube, tmp_path):
    model, state = cube
    sphcut.write_particles_vtu(tmp_path / "p.vtu", model, state)
    text = (tmp_path / "p.vtu").read_text()
    assert text == sphcut.particles_vtu(model, state)
    assert f'NumberOfPoints="{model.particle_count}"' in text
    for name in ("displacement", "velocity", "kind", "id"):
        assert f'Name="{name}"' in text


def test_pvd_and_cut_surfaces(tmp_path):
    pvd = sphcut.PvdIndex()
    pvd.add(0.5, "p.vtu")
    pvd.write(tmp_path / "p.pvd")
    assert (tmp_path / "p.pvd").read_text() == pvd.text() and 'file="p.vtu"' in pvd.text()
    s = sphcut.CutSurface([0, 0, 0], [0, 0, 1], [0, 1, 0], 1.0, 2.0)
    sphcut.write_cut_surfaces_vtp(tmp_path / "c.vtp", [s])
    assert (tmp_path / "c.vtp").read_text() == sphcut.cut_surfaces_vtp([s])


@pytest.mark.parametrize("fmt", ["obj", "ply", "vtp", sphcut.MeshFormat.PLY])
def test_mesh_files(cube, tmp_path, fmt):
    model, state = cube
    mesh = sphcut.OrganSurface(sphcut.SurfaceSettings(), model.spacing).update(model, state)
    file = tmp_path / "surface.mesh"
    sphcut.write_mesh(file, mesh, fmt)
    assert file.read_bytes() == sphcut.mesh_file_contents(mesh, fmt)


def test_bad_arguments_raise(cube, tmp_path):
    model, state = cube
    mesh = sphcut.OrganSurface(sphcut.SurfaceSettings(), model.spacing).update(model, state)
    with pytest.raises(ValueError, match="stl"):
        sphcut.write_mesh(tmp_path / "s.stl", mesh, "stl")
    with pytest.raises(RuntimeError, match="missing"):
        sphcut.write_particles_vtu(tmp_path / "missing" / "p.vtu", model, state)
    with pytest.raises(ValueError, match="triangle"):
        sphcut.mesh_file_contents(sphcut.TriangleMesh([[0, 0, 0]], [[0, 1, 2]]), "obj")
