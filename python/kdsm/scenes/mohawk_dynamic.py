"""mohawk-dynamic: the mohawk with individual simulated hairs anchored to their KDSM targets,
a shape preserving structure (every 10th strand alternately hardbound or shape preserving)
and soft constraints from simulated hairs to those guides; body collisions via its SDF.
(The dynamic mesh layer is in kdsm-core but not yet wired into this scene.)"""
from __future__ import annotations

from kdsm.scenes import mohawk


def build(scale: float = 1.0, seed: int = 0, frames: int = mohawk.FRAMES):
    """The mohawk scene with dynamics settings in body.extras["dynamics"]."""
    spec = mohawk.build(scale=scale, seed=seed, frames=frames)
    spec.body.extras["dynamics"] = {"mode": "strands", "mass": 2e-6, "guide_fraction": 0.1, "guide_k": 0.0414}
    spec.name = "mohawk-dynamic"
    spec.description = "The mohawk with simulated hairs, shape preserving guides and soft constraints."
    return spec
