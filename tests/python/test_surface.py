"""The organ surface as (V, F) arrays and as meshes (python/surface.cpp)."""
import numpy as np
import pytest

import sphcut


@pytest.fixture
def cube(small_scene_dict):
    scene = sphcut.Scene.from_dict(small_scene_dict)
    model = sphcut.Model(scene)
    return model, sphcut.initial_state(model, scene)


def test_extract_surface_gives_vertex_and_triangle_arrays(cube):
    model, state = cube
    V, F = sphcut.extract_surface(model, state)
    assert V.ndim == 2 and V.shape[1] == 3 and V.dtype == np.float64 and len(V) > 0
    assert F.ndim == 2 and F.shape[1] == 3 and F.dtype == np.int32 and len(F) > 0
    assert F.min() >= 0 and F.max() < len(V)
    # Views of the extracted mesh, which they keep alive.
    assert V.base is not None and F.base is not None
    # The cube at rest is one closed piece with its surface on the material faces
    # (x, y, z in [0, 1]); marching cubes on a 20-cell grid rounds the edges and corners.
    mesh = sphcut.TriangleMesh(V, F)
    analysis = sphcut.analyse_mesh(mesh)
    assert analysis.closed_manifold and analysis.consistently_oriented
    assert len(analysis.components) == 1
    assert V.min(axis=0) == pytest.approx([0, 0, 0], abs=0.05)
    assert V.max(axis=0) == pytest.approx([1, 1, 1], abs=0.05)


def test_organ_surface_matches_extract_surface(cube):
    model, state = cube
    organ = sphcut.OrganSurface(sphcut.SurfaceSettings(), model.spacing)
    mesh = organ.update(model, state)
    V, F = sphcut.extract_surface(model, state)
    assert np.array_equal(mesh.vertices, V) and np.array_equal(mesh.triangles, F)
    assert mesh.normals.shape == V.shape
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)
    assert organ.has_mesh and organ.update_count == 1 and organ.face_offset > 0


def test_settings_are_used_and_checked(cube):
    model, state = cube
    settings = sphcut.SurfaceSettings()
    settings.density.resolution = 10
    coarse, _ = sphcut.extract_surface(model, state, settings)
    fine, _ = sphcut.extract_surface(model, state)
    assert len(coarse) < len(fine)
    settings.density.resolution = 0
    with pytest.raises(ValueError, match="resolution"):
        sphcut.extract_surface(model, state, settings)
    with pytest.raises(ValueError, match="resolution"):
        settings.validate()
