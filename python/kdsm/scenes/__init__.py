"""Procedural reference scenes: deterministic bodies with skeleton animation and grooms."""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from kdsm.body import Body
from kdsm.groom import Groom


@dataclass
class SceneSpec:
    """A ready-to-simulate scene.

    name            scene name
    body            skinned, animated body (rest mesh closed and manifold)
    groom           rest-pose strands bound to body triangles
    description     one line for humans
    frames          default frame count of the animation
    kdsm_cell_size  KDSM tet size in metres, None = let the KDSM builder choose
    build_kdsm      a scene-made KDSM instead of the lattice: f(body, groom, cell_size=) ->
                    (Kdsm, Embedding), or None
    """

    name: str
    body: Body
    groom: Groom
    description: str
    frames: int
    kdsm_cell_size: float | None = None
    build_kdsm: Callable | None = None


#: The built-in scenes that are scene files over a built-in body (kdsm.scenes.bodies): `kdsm
#: demo NAME` runs files/NAME.toml, which a user can copy and change (examples/builtin/).
FILES = Path(__file__).parent / "files"


def file_names() -> list[str]:
    """The built-in scenes defined by a packaged scene file."""
    return sorted(p.stem for p in FILES.glob("*.toml"))


def scene_file(name: str, *, scale: float | None = None, seed: int | None = None):
    """The validated kdsm.scene.SceneFile of built-in scene `name` (files/NAME.toml), with its
    hair count `scale` and `seed` replaced when given."""
    from kdsm.scene import load_scene_file

    sf = load_scene_file(FILES / f"{name}.toml")
    if scale is not None:
        sf.scale = float(scale)
    if seed is not None:
        sf.seed = int(seed)
    return sf


def _from_file(name: str):
    def build(scale: float = 1.0, seed: int = 0) -> SceneSpec:
        from kdsm import driver

        spec = driver.job(scene_file(name, scale=scale, seed=seed)).spec
        spec.description = describe(name)
        return spec

    return build


#: The hair scenes, each a packaged scene file over a built-in body.
_HAIR_SCENES = ("mohawk", "bear", "mohawk-dynamic", "bear-slosh", "bear-blendshape", "carpet", "carpet-adaptive",
                "mohawk-long")


def _builders():
    return {n: _from_file(n) for n in _HAIR_SCENES}


_DESCRIPTIONS = {
    "mohawk": "head and neck turning and nodding, 1,263 mohawk strands / 15,784 particles (2 s)",
    "bear": "quadruped trotting, fur over the body: 540,078 strands / 20,885,989 particles at --scale 1",
    "carpet": "dynamic: 2,145 upright strands / 113,693 particles brushed by a rod, every hair simulated",
    "mohawk-dynamic": "dynamic: the mohawk on a dynamic KDSM, its hairs simulated with shape preserving guides",
    "mohawk-long": "dynamic: 9,703 long strands / 69,439 particles on the mohawk head, dynamic KDSM + simulated hairs",
    "bear-slosh": "dynamic: the bear shaking itself, fur hardbound to a sloshing dynamic KDSM",
    "carpet-adaptive": "dynamic: the carpet with at most 150 hairs simulated at once (adaptive activation)",
    "bear-blendshape": "the bear walking into a rising water line: fur dry -> sagged -> matted, paws first",
}


def describe(name: str) -> str:
    """One line about scene `name`."""
    return _DESCRIPTIONS.get(name, _WATER_DESCRIPTIONS.get(name, _COUPLED_DESCRIPTIONS.get(name, "")))


# Water scenes (kdsm.water.WaterScene, run by kdsm.water.run_water rather than the hair pipeline).
_WATER_DESCRIPTIONS = {
    "pool": "water: a ball and then the walking bear entering a tank of water",
    "zalesak": "water validation: Zalesak's slotted disk, one rotation of passive advection",
    "dam-break": "water validation: a collapsing water column (Martin & Moyce 1952)",
    "whale-breach": "water: a hairless whale breaching, hairless KDSM drag on (--whale-drag off|on|STRENGTH)",
}


def water_names() -> list[str]:
    """Names of the water scenes."""
    return list(_WATER_DESCRIPTIONS)


def build_water(name: str, scale: float = 1.0, drag=None):
    """Builds water scene `name` (`scale` multiplies its resolution) as a kdsm.water.WaterScene;
    `drag` ("off", "on", a strength in 1/s) is whale-breach's hairless KDSM drag (default on).
    `pool` and `dam-break` are their scene files (files/NAME.toml), whose [scene] scale is
    the water grid's resolution."""
    from kdsm.scenes import whale_breach, zalesak

    if drag is not None and name != "whale-breach":
        raise KeyError(f"drag: only the whale-breach scene has hairless KDSM drag, not {name!r}")
    if name == "whale-breach":
        return whale_breach.build(scale=scale, drag="on" if drag is None else drag)
    if name == "zalesak":
        return zalesak.build(n=max(8, int(round(100 * scale))))
    if name not in water_names():
        raise KeyError(f"unknown water scene {name!r}; known: {', '.join(water_names())}")
    from kdsm import driver

    return driver.job(scene_file(name, scale=scale)).scene


# Hair in water (kdsm.coupling.CoupledScene, run by kdsm.coupling.run_coupled).
_COUPLED_DESCRIPTIONS = {
    "bear-water": "hair+water: the bear walks out of a pool; soaked fur sags and mats as it emerges",
    "bear-pour": "hair+water: a column of water poured over the standing bear's back",
}


def coupled_names() -> list[str]:
    """Names of the hair-in-water scenes."""
    return list(_COUPLED_DESCRIPTIONS)


def build_coupled(name: str, scale: float = 0.01, grid_scale: float = 1.0, frames: int | None = None):
    """Builds hair-in-water scene `name` (its scene file files/NAME.toml) as a
    kdsm.coupling.CoupledScene: `scale` hair counts, `grid_scale` the
    water resolution, `frames` the body's animation length (default the file's)."""
    if name not in coupled_names():
        raise KeyError(f"unknown hair-in-water scene {name!r}; known: {', '.join(coupled_names())}")
    from kdsm import driver

    sf = scene_file(name, scale=scale)
    sf.water = driver.regrid(sf.water, sf.water["cell_size"] / grid_scale)
    if frames is not None:
        sf.body_frames = int(frames)
    return driver.job(sf).scene


def water_run_options(scene) -> dict:
    """Keyword arguments of kdsm.water.run_water a water scene needs beyond itself (the
    whale's drag forcing and its stats.json entries); {} for the others."""
    from kdsm.scenes import whale_breach

    if isinstance(scene, whale_breach.WhaleScene):
        return {"forcing": scene.forcing, "extra_stats": whale_breach.extra_stats(scene)}
    return {}


def names() -> list[str]:
    """Names of the known scenes."""
    return list(_builders())


def build(name: str, scale: float = 1.0, seed: int = 0) -> SceneSpec:
    """Builds scene `name`; `scale` multiplies strand and particle counts (rounded)."""
    builders = _builders()
    if name not in builders:
        raise KeyError(f"unknown scene {name!r}; known scenes: {', '.join(builders)}")
    if not scale > 0:
        raise ValueError("scale must be positive")
    return builders[name](scale=scale, seed=seed)


#: What `--scale` multiplies, per scene kind.
_SCALE_MEANS = {"hair": "hair counts", "water": "grid resolution", "coupled": "hair counts"}


def demo_scale(name: str) -> float:
    """The scale `kdsm demo NAME` runs at without --scale."""
    # Scene files keep theirs in [scene] scale; the validation scenes run at 1.
    return scene_file(name).scale if name in file_names() else 1.0


def default_size(name: str) -> str:
    """`kdsm scenes`' line about the demo's default size and the paper-scale command."""
    kind = "water" if name in water_names() else "coupled" if name in coupled_names() else "hair"
    if name in file_names():
        from kdsm import driver

        # A scene file's scale is its hair count scale, or without hair the water grid's resolution.
        kind = "hair" if driver.has_hair(scene_file(name)) else "water"
    s = demo_scale(name)
    line = f"--scale {s:g} ({_SCALE_MEANS[kind]})"
    if name.startswith("bear") and s != 1.0:
        line += f"; the paper's 540,078 strands / 20,885,989 particles: kdsm demo {name} --scale 1"
    return line
