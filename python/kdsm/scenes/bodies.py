"""Built-in bodies for scene files (`[body] builtin = "bear"`): a procedural character with
its animation (`motion`) and its own fur, so a built-in scene is a scene file over a built-in
body with the same [hair], [styles], [water], [coupling] and [hairless] sections a user
writes for a file body."""
from __future__ import annotations

from collections.abc import Callable


def _bear_motions() -> dict[str, Callable]:
    from kdsm.scenes import bear, bear_pour, bear_slosh, bear_water, pool

    return {"trot": bear.animation, "stand": bear_pour.stand, "walk-out": bear_water.walk_out,
            "shake": bear_slosh.shake, "stand-trot": pool.stand_trot}


def _registry() -> dict[str, tuple[Callable, Callable, int]]:
    """name -> (motions() -> {motion: f(frames)}, build(scale, seed, frames, motion) -> SceneSpec,
    default frame count)."""
    from kdsm.scenes import bear, carpet, mohawk, whale

    def build_bear(scale, seed, frames, motion):
        return bear.build(scale=scale, seed=seed, frames=frames, motion=_bear_motions()[motion or "trot"])

    def build_whale(scale, seed, frames, motion):
        from kdsm.scenes import SceneSpec

        return SceneSpec(name="whale", body=whale.body(max(frames, 2)), groom=None, frames=frames,
                         description="a hairless whale breaching")

    return {
        "mohawk": (lambda: {"turn": None}, lambda s, seed, f, m: mohawk.build(scale=s, seed=seed, frames=f),
                   mohawk.FRAMES),
        "bear": (_bear_motions, build_bear, bear.FRAMES),
        "carpet": (lambda: {"brush": None}, lambda s, seed, f, m: carpet.build(scale=s, seed=seed, frames=f),
                   carpet.FRAMES),
        "whale": (lambda: {"breach": None}, build_whale, 60),
    }


def names() -> list[str]:
    """The built-in bodies."""
    return list(_registry())


def motions(name: str) -> list[str]:
    """The motions built-in body `name` can play (the first is its default)."""
    return list(_registry()[name][0]())


def default_frames(name: str) -> int:
    """The frame count of body `name`'s animation unless a scene file sets body.frames."""
    return _registry()[name][2]


#: The fur scale a body builder grows when the scene file brings its own hair: the body
#: builders grow their fur with the body, so the smallest fur (one strand) is grown and dropped.
_NO_FUR = 1e-12


def build(name: str, *, scale: float = 1.0, seed: int = 0, frames: int | None = None, motion: str | None = None,
          fur: bool = True):
    """The SceneSpec (body and fur, no stage settings) of built-in body `name` playing `motion`
    for `frames` frames; `scale` multiplies the fur's strand and particle counts. Without `fur`
    the groom is None (the scene file's [groom] replaces it)."""
    _, make, default = _registry()[name]
    spec = make(scale if fur else _NO_FUR, seed, default if frames is None else frames, motion)
    spec.body.extras.pop("dynamics", None)  # stage settings come from the scene file
    spec.body.extras.pop("styles", None)
    if not fur:
        spec.groom = None
    return spec
