"""MuJoCo meshes as compact indexed triangle meshes with creased normals, for the page to draw.

MuJoCo keeps a mesh's vertices split per face (the desk's Panda: 396k vertices for 134k
triangles). Here they are welded to shared positions, decimated to at most ``MAX_TRIANGLES`` each
(quadric edge collapse, ``fast-simplification``: a software renderer's frame time grows with
them, and the Panda's links are smooth castings), given normals smoothed across edges flatter
than ``CREASE_DEGREES`` and kept sharp across sharper ones (as CAD viewers shade), and split
again only where a vertex has more than one normal. The page gets them ready to draw and
computes nothing (computing the normals in the browser took 3.4 s of page load).
"""

from __future__ import annotations

import fast_simplification
import numpy as np

MAX_TRIANGLES = 1200  # per mesh; the Panda's largest visual meshes have 12-15k
CREASE_DEGREES = 30.0
NORMAL_STEPS = 127  # normals are sent as signed bytes: unit vectors times this


def weld(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique vertex positions and the triangles indexing them (degenerate ones dropped)."""
    vertices = np.ascontiguousarray(vertices)
    rows = vertices.view(np.dtype((np.void, vertices.dtype.itemsize * vertices.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    triangles = inverse.reshape(-1)[triangles]
    keep = (
        (triangles[:, 0] != triangles[:, 1])
        & (triangles[:, 1] != triangles[:, 2])
        & (triangles[:, 0] != triangles[:, 2])
    )
    return vertices[first], triangles[keep]


def decimate(vertices: np.ndarray, triangles: np.ndarray, most: int = MAX_TRIANGLES) -> tuple[np.ndarray, np.ndarray]:
    """At most ``most`` triangles, by quadric edge collapse (a mesh that has fewer is kept as it is)."""
    if len(triangles) <= most:
        return vertices, triangles
    points, faces = fast_simplification.simplify(
        vertices.astype(np.float64), triangles.astype(np.int64), target_count=most
    )
    return points.astype(vertices.dtype), faces


def creased_normals(vertices: np.ndarray, triangles: np.ndarray, crease_degrees: float = CREASE_DEGREES) -> np.ndarray:
    """One normal per triangle corner, (3 * len(triangles), 3): the area-weighted mean of the
    normals of the triangles around the corner's vertex that bend less than ``crease_degrees``
    from the corner's own triangle."""
    a, b, c = (vertices[triangles[:, k]].astype(float) for k in range(3))
    cross = np.cross(b - a, c - a)  # along the face normal, as long as twice the face's area
    unit = cross / np.maximum(np.linalg.norm(cross, axis=1), 1e-20)[:, None]
    corner_vertex = triangles.reshape(-1)
    corner_face = np.repeat(np.arange(len(triangles)), 3)
    # Every (corner, face around the corner's vertex) pair, from the corners sorted by vertex.
    by_vertex = np.argsort(corner_vertex, kind="stable")
    counts = np.bincount(corner_vertex, minlength=len(vertices))
    first = np.cumsum(counts) - counts
    degree = counts[corner_vertex]
    pair_corner = np.repeat(np.arange(len(corner_vertex)), degree)
    rank = np.arange(len(pair_corner)) - np.repeat(np.cumsum(degree) - degree, degree)
    pair_face = corner_face[by_vertex[first[corner_vertex][pair_corner] + rank]]
    bends = np.einsum("ij,ij->i", unit[corner_face[pair_corner]], unit[pair_face])
    keep = bends > np.cos(np.radians(crease_degrees))
    corner, face = pair_corner[keep], pair_face[keep]
    normals = np.stack([np.bincount(corner, cross[face, k], minlength=len(corner_vertex)) for k in range(3)], axis=1)
    return normals / np.maximum(np.linalg.norm(normals, axis=1), 1e-20)[:, None]


def draw_mesh(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A mesh as the page draws it: positions (n, 3) float32, normals (n, 3) int8 (unit times
    ``NORMAL_STEPS``) and triangles (m, 3) indexing them."""
    positions, triangles = decimate(*weld(vertices, faces))
    normals = np.round(creased_normals(positions, triangles) * NORMAL_STEPS).astype(np.int64)
    # One vertex per distinct (position, normal) pair.
    corner = triangles.reshape(-1).astype(np.int64)
    key = (corner << 24) | ((normals[:, 0] + 128) << 16) | ((normals[:, 1] + 128) << 8) | (normals[:, 2] + 128)
    _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
    return (
        positions[corner[first]].astype(np.float32),
        normals[first].astype(np.int8),
        inverse.reshape(-1, 3),
    )
