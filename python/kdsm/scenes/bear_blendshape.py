"""bear-blendshape: the bear walking while a water line rises along its legs and body; the
fur goes dry → sagged → matted through three styles bound into the KDSM, paws first (a
faster interpolation speed on the paws and lower legs than on the back)."""
from __future__ import annotations

from kdsm.scenes import bear

FRAMES = 72  # 3 s
WATER_TIMES = [0.0, 2.6]  # s
WATER_HEIGHTS = [-0.1, 1.15]  # m: below the paws to above the back

STYLES = {
    "makers": {
        "dry": {"maker": "dry", "knot": 0.0,
                "render": {"colour": (0.36, 0.25, 0.16), "specular": 0.3, "roughness": 0.6, "width_scale": 1.0}},
        "sagged": {"maker": "sag", "knot": 0.5, "hair_mass": 2.0, "water_ratio": 3.0, "k_anchor": 0.05,
                   "render": {"colour": (0.22, 0.15, 0.10), "specular": 0.5, "roughness": 0.4, "width_scale": 0.85}},
        "matted": {"maker": "matte", "knot": 1.0, "strength": 0.85,
                   "render": {"colour": (0.12, 0.08, 0.05), "specular": 0.8, "roughness": 0.2, "width_scale": 0.7}},
    },
    "water_line": {"times": WATER_TIMES, "heights": WATER_HEIGHTS, "band": 0.15},
    # 1/s: the look reaches the water's wetness in about 1/k seconds.
    "speed": {"regions": {"paw": 8.0, "lower": 4.0}, "default": 1.2},
}


def build(scale: float = 1.0, seed: int = 0, frames: int = FRAMES):
    """The bear scene with body.extras["styles"] (see kdsm.styles.build_style_run)."""
    spec = bear.build(scale=scale, seed=seed, frames=frames)
    spec.body.extras["styles"] = {k: (dict(v) if isinstance(v, dict) else v) for k, v in STYLES.items()}
    spec.name = "bear-blendshape"
    spec.frames = frames
    spec.description = "The bear walking into rising water: dry, sagged and matted fur styles blended by wetness."
    return spec
