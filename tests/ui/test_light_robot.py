"""The light scene's robot: vertex clustering keeps the shape with far fewer triangles
(``app.ui.page.light_robot``)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from app.ui.page.light_robot import clustered, full_mesh_nodes, light_urdf, triangle_count


def test_clustering_a_fine_sphere_keeps_its_shape_with_far_fewer_triangles() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.1)  # 20480 triangles
    cell_m = 0.02
    v, f = clustered(sphere.vertices, sphere.faces, cell_m)
    assert v.dtype == np.float32 and f.dtype == np.uint32
    assert 50 < len(f) < len(sphere.faces) / 20
    assert f.max() == len(v) - 1 and f.min() == 0, "every vertex kept is used"
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    assert len(np.unique(np.sort(f, axis=1), axis=0)) == len(f), "no triangle twice"
    radius = np.linalg.norm(v, axis=1)
    assert np.all(np.abs(radius - 0.1) < cell_m), "each vertex stays within a cell of the surface"
    normals = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    outward = np.einsum("ij,ij->i", normals, v[f].mean(axis=1))
    assert (outward > 0).mean() > 0.95, "the triangles keep their winding (facing out)"


def test_a_coarse_mesh_is_left_as_it_is() -> None:
    box = trimesh.creation.box(extents=(0.3, 0.2, 0.1))
    v, f = clustered(box.vertices, box.faces, 0.006)
    assert len(f) == len(box.faces) == 12
    assert np.allclose(np.sort(v, axis=0), np.sort(box.vertices, axis=0), atol=1e-6)


def test_the_light_sawyer_has_a_fraction_of_the_triangles_and_the_same_links() -> None:
    from app.robot.config import RobotConfig
    from app.robot.display import load_display_robot
    from app.robot.model import RobotModel

    robot = load_display_robot(RobotModel(RobotConfig.load("sawyer")))
    if not robot.real_meshes:
        pytest.skip("Rethink's meshes are not cached (handsfree robots fetch sawyer)")
    full = triangle_count(robot.urdf)
    light_robot = light_urdf(robot.urdf)
    light = triangle_count(light_robot)
    print(f"Sawyer triangles: full {full}, light {light}")
    assert light < full / 3
    assert triangle_count(robot.urdf) == full, "the display robot itself is untouched"
    assert set(light_robot.scene.geometry) == set(robot.urdf.scene.geometry)
    for name, mesh in robot.urdf.scene.geometry.items():
        low = light_robot.scene.geometry[name]
        assert np.allclose(low.bounds, mesh.bounds, atol=0.006), name
    names = [node.name for node in full_mesh_nodes(robot.urdf)]
    assert len(names) == len(set(names)) == len(robot.urdf.scene.geometry)
    assert all(name.startswith("/robot/visual/") for name in names)
