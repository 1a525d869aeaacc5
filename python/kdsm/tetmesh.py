"""The KDSM: construction in the reference pose, embedding, and per-frame skinning.

Arrays follow docs/design.md §2: vertices (V,3) float32 metres, tets (T,4) uint32, particle
embeddings as tet (P,) uint32 + bary (P,3) float32 (the fourth weight is 1 - sum).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kdsm import _core
from kdsm.body import Body
from kdsm.errors import KdsmError
from kdsm.groom import Groom


@dataclass
class Embedding:
    """Per-particle location in the reference KDSM: tet (P,) uint32, bary (P,3) float32."""

    tet: np.ndarray
    bary: np.ndarray
    outside: int = 0


@dataclass
class Kdsm:
    """A kinematically deforming skinned tet mesh in its reference pose.

    vertices      (V,3) float32, metres
    tets          (T,4) uint32, positively oriented
    phi           (V,) float32, body signed distance at each vertex (negative inside), metres
    skin_weights  (V,J) float32, LBS weights transferred from the body and smoothed
    fixed         (V,) bool, vertices held at their skinned position by inversion repair
    cell_size     lattice cube edge, metres
    """

    vertices: np.ndarray
    tets: np.ndarray
    phi: np.ndarray
    skin_weights: np.ndarray
    fixed: np.ndarray
    cell_size: float
    quality: dict = field(default_factory=dict)

    @property
    def vertex_count(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def tet_count(self) -> int:
        return int(self.tets.shape[0])


def default_cell_size(body: Body, groom: Groom | None) -> float:
    """Lattice cube edge from the body size and the hair length (metres)."""
    size = body.size()
    cell = size / 14.0
    if groom is not None and groom.strand_count:
        lengths = groom.rest_lengths()
        hair = float(np.add.reduceat(lengths, groom.strand_offsets[:-1].astype(np.int64)).mean())
        # Several cells across the hair volume keep the embedding's interpolation smooth.
        cell = min(cell, max(hair, size / 40.0))
    return float(cell)


def kdsm_skin_weights(body: Body, vertices: np.ndarray, tets: np.ndarray, smoothing_iterations: int = 4) -> np.ndarray:
    """(V,J) float32 LBS weights of tet-mesh `vertices`: the barycentric blend of the weights
    of each vertex's closest rest body triangle, then `smoothing_iterations` Jacobi steps over
    the tets. (V,0) for a point-cached body, which skins the KDSM by triangle frames instead."""
    if body.skin_weights is None:
        return np.zeros((len(vertices), 0), np.float32)
    _, _, tri, bary = _core.closest_points(body.rest_vertices, body.triangles, vertices)
    weights = _core.transfer_weights(body.skin_weights, body.triangles, tri.astype(np.uint32), bary)
    if smoothing_iterations:
        weights = _core.smooth_weights(weights, tets, smoothing_iterations, 0.5)
    return weights


def build_kdsm(
    body: Body,
    groom: Groom | None = None,
    *,
    cell_size: float | None = None,
    band_inside: float | None = None,
    band_outside: float | None = None,
    hold_distance: float | None = None,
    smoothing_iterations: int = 4,
) -> tuple[Kdsm, Embedding | None]:
    """Builds the KDSM around `body` (and the hair of `groom`) in the reference pose.

    A BCC lattice of cube edge `cell_size` (default from body size and hair length) is cut
    to the tets overlapping the body shell (`band_inside` inside to `band_outside` outside the
    skin, default half a cell each) plus every tet that holds a hair particle. Skin weights are
    transferred from the closest body-surface point and smoothed over the tets; vertices with
    phi < `hold_distance` (default half a cell) are held by inversion repair.
    Returns the KDSM and the groom's embedding (None without a groom).
    """
    if body.skin_weights is None and body.point_cache is None:
        raise KdsmError(f"body '{body.name}': has no skin weights (a skeleton is needed to skin the KDSM)")
    h = float(cell_size) if cell_size is not None else default_cell_size(body, groom)
    if not np.isfinite(h) or h <= 0:
        raise KdsmError(f"kdsm.cell_size: expected a positive length in metres, got {cell_size}")
    band_in = 0.5 * h if band_inside is None else float(band_inside)
    band_out = 0.5 * h if band_outside is None else float(band_outside)
    hold = 0.5 * h if hold_distance is None else float(hold_distance)
    lo = body.rest_vertices.min(axis=0)
    hi = body.rest_vertices.max(axis=0)
    particles = np.zeros((0, 3), np.float32) if groom is None else np.ascontiguousarray(groom.points, np.float32)
    if len(particles):
        lo = np.minimum(lo, particles.min(axis=0))
        hi = np.maximum(hi, particles.max(axis=0))
    # Pad the lattice past the body's box by the outer band (at least 2 cells), so a shell
    # thicker than the default is not cut off at the box.
    pad = max(2, int(np.ceil(band_out / h)) + 1)
    origin, dims, lattice_vertices = _core.bcc_lattice(lo.tolist(), hi.tolist(), h, pad)
    lattice_phi = _core.signed_distance(body.rest_vertices, body.triangles, lattice_vertices)
    built = _core.build_kdsm_from_lattice(origin, h, dims, lattice_phi, particles, band_in, band_out)
    vertices = built["vertices"]
    tets = built["tets"]
    weights = kdsm_skin_weights(body, vertices, tets, smoothing_iterations)
    kdsm = Kdsm(
        vertices=vertices,
        tets=tets,
        phi=built["phi"],
        skin_weights=weights,
        fixed=built["phi"] < hold,
        cell_size=h,
        quality=_core.tet_quality(vertices, tets),
    )
    embedding = None
    if groom is not None:
        embedding = Embedding(tet=built["particle_tet"], bary=built["particle_bary"], outside=0)
    return kdsm, embedding


def kdsm_phi(kdsm: Kdsm, body: Body) -> np.ndarray:
    """(V,) float32: the signed distance (m, negative inside) of the rest body at the
    reference KDSM vertices, exact; the field the KDSM pushout interpolates in every frame."""
    return _core.signed_distance(np.ascontiguousarray(body.rest_vertices, np.float32),
                                 np.ascontiguousarray(body.triangles, np.uint32),
                                 np.ascontiguousarray(kdsm.vertices, np.float32)).astype(np.float32)


def embed(kdsm: Kdsm, points: np.ndarray) -> Embedding:
    """Embeds rest-pose `points` (P,3) in the reference KDSM: tet and barycentric weights.
    Particles outside every tet get the nearest tet's extrapolated weights and are counted."""
    tet, bary, outside = _core.embed(kdsm.vertices, kdsm.tets, np.ascontiguousarray(points, np.float32))
    return Embedding(tet=tet, bary=bary, outside=int(outside))


def reconstruct(kdsm_vertices: np.ndarray, kdsm: Kdsm, embedding: Embedding) -> np.ndarray:
    """(P,3) float32: particle positions through `embedding` in the deformed KDSM vertices."""
    return _core.reconstruct(kdsm_vertices, kdsm.tets, embedding.tet, embedding.bary)


@dataclass
class SkinnedKdsm:
    """The KDSM at one frame: skinned and repaired vertices, the inverted-tet counts, and each
    tet the repair left inverted as dict(tet, volume (m^3), held_corners, why)."""

    skinned: np.ndarray
    vertices: np.ndarray
    inverted_skinned: int
    inverted_repaired: int
    inverted_left: list = field(default_factory=list)


def skin_kdsm(kdsm: Kdsm, body: Body, frame: int, *, repair: bool = True, repair_iterations: int = 20) -> SkinnedKdsm:
    """Skins the KDSM at `frame` by LBS, then relaxes the free vertices quasistatically to
    undo inverted tets (the held vertices keep their skinned position). Depends only on
    the frame's pose, so any frame computed alone equals the same frame in a sequence."""
    if body.skeleton is None and body.point_cache is not None:
        from kdsm.point_cache import skin_by_triangle_frames

        skinned = skin_by_triangle_frames(kdsm.vertices, body, frame)
    else:
        skinned = _core.skin_points(kdsm.vertices, kdsm.skin_weights, body.skinning_matrices(frame))
    if not repair:
        n = int(_core.tet_quality(skinned, kdsm.tets)["inverted"])
        return SkinnedKdsm(skinned, skinned, n, n)
    repaired, report = _core.repair_inversions(kdsm.vertices, kdsm.tets, kdsm.fixed, skinned, repair_iterations)
    return SkinnedKdsm(skinned, repaired, int(report["inverted_before"]), int(report["inverted_after"]), list(report["left"]))
