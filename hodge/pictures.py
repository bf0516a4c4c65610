"""Pictures of decompositions (matplotlib, off-screen): one panel per part on the surface.

Each panel shows the triangle mesh shaded by the magnitude of the part (face colour, shared
colour scale across panels so sizes compare) and arrows of the part at a subset of faces.
"""

from __future__ import annotations

import numpy as np

from dec.files import atomic_output

__all__ = ["plot_parts"]

# smallest side of the 3D box, relative to the largest: a flat mesh still gets a drawable box
_MIN_ASPECT = 1e-9


def plot_parts(V, F, parts: dict, path, *, title: str = "", max_arrows: int = 350,
               elev: float = 50.0, azim: float = -60.0, boundary_edges=None) -> str:
    """Write a PNG with one 3D panel per entry of ``parts`` (name -> ``(m, 3)`` face field).

    ``boundary_edges`` (``(k, 2)`` vertex pairs), when given, are drawn as black lines (the
    boundary loops of an open surface). Returns the path written. Uses the Agg backend (no
    display needed).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    V = np.asarray(V, dtype=float)
    F = np.asarray(F)
    tri = V[F]
    cent = tri.mean(axis=1)
    mags = {k: np.linalg.norm(np.asarray(p, dtype=float), axis=1) for k, p in parts.items()}
    vmax = max(float(m.max()) for m in mags.values()) or 1.0
    rng = np.random.default_rng(0)
    pick = rng.choice(len(F), size=min(max_arrows, len(F)), replace=False)
    extent = float(np.ptp(V, axis=0).max())
    n = len(parts)
    cols = 2 if n > 1 else 1
    rows = (n + cols - 1) // cols
    fig = plt.figure(figsize=(6.0 * cols, 5.0 * rows))
    cmap = plt.get_cmap("viridis")
    for i, (name, p) in enumerate(parts.items()):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d", computed_zorder=False)
        coll = Poly3DCollection(tri, facecolors=cmap(mags[name] / vmax), edgecolor="none",
                                alpha=0.9, zorder=1)
        ax.add_collection3d(coll)
        if boundary_edges is not None and len(boundary_edges):
            ax.add_collection3d(Line3DCollection(V[np.asarray(boundary_edges)], colors="black",
                                                 linewidths=1.6, zorder=3))
        p = np.asarray(p, dtype=float)[pick]
        scale = 0.08 * extent / (np.percentile(np.linalg.norm(p, axis=1), 95) or 1.0)
        c = cent[pick]
        ax.quiver(c[:, 0], c[:, 1], c[:, 2], p[:, 0] * scale, p[:, 1] * scale,
                  p[:, 2] * scale, color="crimson", linewidth=0.8, arrow_length_ratio=0.35,
                  zorder=2)
        lo, hi = V.min(axis=0), V.max(axis=0)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_zlim(lo[2], hi[2])
        ax.set_box_aspect(np.maximum(hi - lo, _MIN_ASPECT * extent))
        ax.view_init(elev=elev, azim=azim)
        ax.set_axis_off()
        rms = float(np.sqrt(np.mean(mags[name] ** 2)))
        head = f"{title}: {name}" if (title and n == 1) else name
        ax.set_title(f"{head}\nrms |v| = {rms:.3g}", fontsize=11)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, vmax))
    fig.subplots_adjust(left=0.0, right=0.86, bottom=0.02, top=0.9, wspace=0.0, hspace=0.05)
    cax = fig.add_axes((0.89, 0.2, 0.02, 0.6))
    fig.colorbar(sm, cax=cax, label="|part| (shared scale)")
    if title and n > 1:
        fig.suptitle(title, fontsize=13)
    with atomic_output(path) as tmp:           # temporary name, then rename (dec.files)
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return str(path)
