"""Small named meshes shared by the metric and Laplacian tests (built inline with numpy and
scipy's convex hull, independent of dec.primitives)."""

import itertools
import math

import numpy as np
from scipy.spatial import ConvexHull


def right_triangle():
    return np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), np.array([[0, 1, 2]])


def octahedron():
    V = np.vstack([np.eye(3), -np.eye(3)])
    return V, ConvexHull(V).simplices.astype(np.int64)


def icosahedron():
    p = (1 + math.sqrt(5)) / 2
    base = np.array([[0, s, t * p] for s in (-1, 1) for t in (-1, 1)], dtype=float)
    V = np.vstack([np.roll(base, r, axis=1) for r in range(3)])
    return V, ConvexHull(V).simplices.astype(np.int64)


def sphere_hull(n=40, seed=1):
    P = np.random.default_rng(seed).normal(size=(n, 3))
    P /= np.linalg.norm(P, axis=1)[:, None]
    return P, ConvexHull(P).simplices.astype(np.int64)


def torus(nu=8, nv=6, R=2.0, r=0.7):
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    u, v = 2 * np.pi * i.ravel() / nu, 2 * np.pi * j.ravel() / nv
    V = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u),
                  r * np.sin(v)], axis=1)

    def idx(a, b):
        return (a % nu) * nv + b % nv

    i, j = i.ravel(), j.ravel()
    a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
    return V, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def kuhn(g=2, jitter=0.0, seed=0):
    """Unit cube, g^3 cubes each split into the 6 Kuhn tets; interior vertices jittered."""
    ax = np.arange(g + 1)
    V = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3) / g

    def idx(c):
        return (c[0] * (g + 1) + c[1]) * (g + 1) + c[2]

    T = []
    for cell in itertools.product(range(g), repeat=3):
        for perm in itertools.permutations(range(3)):
            c = list(cell)
            row = [idx(c)]
            for axis in perm:
                c[axis] += 1
                row.append(idx(c))
            T.append(row)
    if jitter:
        inner = np.all((V > 0) & (V < 1), axis=1)
        V[inner] += jitter / g * np.random.default_rng(seed).uniform(-1, 1, (inner.sum(), 3))
    return V, np.array(T)
