"""The robot's meshes for the light scene: fewer triangles, the same shape to the eye.

Rethink's Sawyer meshes hold 146k triangles; a browser that draws WebGL in software
spends most of a frame on them. :func:`clustered` merges the vertices that fall into one
cubic cell (vertex clustering, Rossignac and Borrel 1993) and drops the triangles that
collapse; with cells of ``CELL_M`` the arm keeps its outline and the gripper its fingers.
:func:`light_urdf` gives a copy of the display URDF whose visual meshes are clustered, for
the scene every viewer gets first; :func:`full_mesh_nodes` lists the original meshes under
the same scene-node names, which a viewer drawing the full scene gets as its own variants
(viser shows a client's variant of a node in place of the shared one).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh

CELL_M = 0.006
"""Edge of the clustering cell [m]: detail finer than this is merged."""


def clustered(vertices: np.ndarray, faces: np.ndarray,
              cell_m: float = CELL_M) -> tuple[np.ndarray, np.ndarray]:
    """The mesh (``vertices`` (n, 3) [m], ``faces`` (m, 3) indices) with the vertices of
    each cubic cell of edge ``cell_m`` [m] merged into their mean; collapsed and repeated
    triangles are dropped, the others keep their winding. Returns (vertices, faces)."""
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(v) == 0 or len(f) == 0:
        return v.astype(np.float32), f.astype(np.uint32)
    _, cell = np.unique(np.floor(v / cell_m).astype(np.int64), axis=0, return_inverse=True)
    cell = cell.ravel()
    count = np.bincount(cell)
    merged = np.zeros((len(count), 3))
    np.add.at(merged, cell, v)
    merged /= count[:, None]
    tri = cell[f]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    _, first = np.unique(np.sort(tri, axis=1), axis=0, return_index=True)
    tri = tri[np.sort(first)]
    used, tri = np.unique(tri, return_inverse=True)
    return merged[used].astype(np.float32), tri.reshape(-1, 3).astype(np.uint32)


def _main_colour(mesh: trimesh.Trimesh) -> np.ndarray:
    """The mesh's main colour (RGBA uint8); grey for a textured or uncoloured mesh."""
    visual = mesh.visual
    if isinstance(visual, trimesh.visual.ColorVisuals):
        return np.asarray(visual.main_color, dtype=np.uint8)
    return np.array([150, 150, 150, 255], dtype=np.uint8)


def light_urdf(urdf: Any, cell_m: float = CELL_M) -> Any:
    """A copy of ``urdf`` (a ``yourdfpy.URDF`` with its visual scene) whose visual meshes
    are :func:`clustered`, each in its mesh's main colour; ``urdf`` itself is untouched."""
    light = copy.copy(urdf)
    scene = urdf.scene.copy()
    for name, mesh in list(scene.geometry.items()):
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        v, f = clustered(mesh.vertices, mesh.faces, cell_m)
        simple = trimesh.Trimesh(v, f, process=False, visual=trimesh.visual.ColorVisuals(
            face_colors=np.tile(_main_colour(mesh), (len(f), 1))))
        scene.geometry[name] = simple
    light._scene = scene
    return light


def triangle_count(urdf: Any) -> int:
    """Triangles of ``urdf``'s visual meshes."""
    return sum(len(m.faces) for m in urdf.scene.geometry.values()
               if isinstance(m, trimesh.Trimesh))


@dataclass(frozen=True)
class MeshNode:
    """One visual mesh as ``viser.extras.ViserUrdf`` adds it: its scene-node ``name`` and
    the mesh in its parent link's frame."""

    name: str
    mesh: trimesh.Trimesh


def node_name(scene: trimesh.Scene, frame: str, root: str) -> str:
    """The scene-node name ViserUrdf gives ``frame`` of ``scene`` under ``root`` (its
    parents' names from the base down, joined by ``/``)."""
    frames = []
    while frame != scene.graph.base_frame:
        frames.append(frame)
        frame = scene.graph.transforms.parents[frame]
    frames.append(root)
    return "/".join(frames[::-1])


def full_mesh_nodes(urdf: Any, root_node_name: str = "/robot") -> tuple[MeshNode, ...]:
    """``urdf``'s visual meshes as ViserUrdf adds them under ``root_node_name``: each
    moved into its parent frame, named as ViserUrdf names it."""
    scene = urdf.scene
    root = f"{root_node_name}/visual".replace("//", "/")
    nodes = []
    for link, mesh in scene.geometry.items():
        if not isinstance(mesh, trimesh.Trimesh):
            continue
        T_parent_link = urdf.get_transform(link, scene.graph.transforms.parents[link],
                                           collision_geometry=False)
        moved = mesh.copy()
        moved.apply_transform(T_parent_link)
        nodes.append(MeshNode(node_name(scene, link, root), moved))
    return tuple(nodes)
