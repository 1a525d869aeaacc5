"""mohawk-dynamic: the mohawk on a dynamic KDSM, with individual simulated hairs anchored to
their targets reconstructed through it, a shape preserving structure (every 10th strand
alternately hardbound or shape preserving) and soft constraints from simulated hairs to those
guides; body collisions via its SDF. Also runs as "dynamic-mesh" (hair hardbound to the
dynamic KDSM), "strands" (hairs targeting the skinned KDSM) or "kinematic"."""
from __future__ import annotations

from kdsm.scenes import mohawk

MODES = ("dynamic-mesh+strands", "dynamic-mesh", "strands")
# Dynamic KDSM: paper stiffnesses; 300 kg/m³ over the tets makes it sag a few millimetres.
MESH = {"density": 300.0, "preroll": 12}


def build(scale: float = 1.0, seed: int = 0, frames: int = mohawk.FRAMES):
    """The mohawk scene with dynamics settings in body.extras["dynamics"]."""
    spec = mohawk.build(scale=scale, seed=seed, frames=frames)
    spec.body.extras["dynamics"] = {"mode": MODES[0], "modes": MODES, "mesh": dict(MESH), "mass": 2e-6,
                                    "guide_fraction": 0.1, "guide_k": 0.0414}
    spec.name = "mohawk-dynamic"
    spec.description = ("The mohawk on a dynamic KDSM with simulated hairs, shape preserving guides and soft "
                        "constraints.")
    return spec
