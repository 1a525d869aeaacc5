"""Hair strands as struct-of-arrays (CSR over strands)."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Groom:
    """Strands of hair particles in the rest pose.

    points          (P,3) float32, metres; strand s is points[offsets[s]:offsets[s+1]], root first
    strand_offsets  (S+1,) uint32, CSR offsets, offsets[0] = 0, offsets[-1] = P
    root_triangle   (S,) uint32, body triangle each root is bound to
    root_bary       (S,3) float32, barycentric coordinates of the root in that triangle
    widths          (P,) float32, metres, render width per particle
    """

    points: np.ndarray
    strand_offsets: np.ndarray
    root_triangle: np.ndarray
    root_bary: np.ndarray
    widths: np.ndarray
    attributes: dict = field(default_factory=dict)

    @property
    def particle_count(self) -> int:
        return int(self.points.shape[0])

    @property
    def strand_count(self) -> int:
        return int(self.strand_offsets.shape[0] - 1)

    def rest_lengths(self) -> np.ndarray:
        """(P,) float32: length of the segment ending at each particle (0 at roots)."""
        seg = np.zeros(self.particle_count, dtype=np.float32)
        d = np.linalg.norm(np.diff(self.points.astype(np.float64), axis=0), axis=1)
        seg[1:] = d
        seg[self.strand_offsets[:-1].astype(np.int64)] = 0.0
        return seg
