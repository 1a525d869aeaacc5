"""Test assets written by the tests themselves: a small mohawk as glTF / UsdSkel / curves."""
import numpy as np

from kdsm.scenes import mohawk

FRAMES = 4


def small_mohawk(scale: float = 0.05, frames: int = FRAMES):
    """The mohawk scene with few strands and frames (body 0.32 m, 3 joints)."""
    return mohawk.build(scale=scale, frames=frames)


def run_frames(body, groom, frames, *, cell_size=None, build=None):
    """Hair positions (F,P,3) of a kinematic run without writing anything."""
    import kdsm

    mesh, emb = (build or kdsm.build_kdsm)(body, groom, cell_size=cell_size)
    out = []
    for f in frames:
        sk = kdsm.skin_kdsm(mesh, body, f)
        bv = kdsm.skin_body(body, f)
        hair, _ = kdsm.kinematic_step(sk.vertices, mesh, emb, groom, bv, body, thickness=1e-3 * body.size())
        out.append(hair)
    return np.stack(out)
