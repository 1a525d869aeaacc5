"""The `kdsm` command: run built-in scenes and scene files."""
from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from kdsm.errors import KdsmError
from kdsm.modes import PUSHOUTS

DEFAULT_DEMO = "bear"


def _frames_arg(text: str) -> tuple[int | None, int | None]:
    """'A:B' (inclusive A, exclusive B, either may be empty) or a single frame 'A'."""
    try:
        if ":" in text:
            a, b = text.split(":", 1)
            return (int(a) if a else None, int(b) if b else None)
        a = int(text)
        return (a, a + 1)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected A:B or a frame number, got {text!r}") from None


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return v


def _count(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected at least 1, got {text!r}")
    return v


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="kdsm", description="Hair and fur through a kinematically deforming skinned mesh.")
    p.add_argument("-v", "--verbose", action="store_true", help="log each stage")
    sub = p.add_subparsers(dest="command", required=True)
    d = sub.add_parser("demo", help="run a built-in scene end to end")
    d.add_argument("scene", nargs="?", default=DEFAULT_DEMO, help=f"built-in scene (default {DEFAULT_DEMO})")
    d.add_argument("--out", type=Path, default=None, help="run directory (default out/SCENE)")
    d.add_argument("--frames", type=_count, default=None, help="number of frames (default: the whole animation)")
    d.add_argument("--scale", type=_positive, default=None, help="hair count scale (1.0 = the paper's counts)")
    d.add_argument("--no-preview", action="store_true", help="skip preview.mp4 and the PNGs")
    d.add_argument("--whale-drag", default=None, metavar="off|on|STRENGTH",
                   help="whale-breach: hairless KDSM drag off, on (keyed default) or a strength in 1/s")
    r = sub.add_parser("run", help="run a scene file")
    r.add_argument("scene_file", type=Path)
    r.add_argument("--out", type=Path, default=None, help="run directory (default [output] dir, or out/NAME)")
    r.add_argument("--frames", type=_frames_arg, default=None, help="frames A:B (B exclusive)")
    for cmd in (d, r):
        cmd.add_argument("--workers", type=_count, default=None,
                         help="local worker processes (default: one per core for big runs)")
        cmd.add_argument("--scheduler", default=None, metavar="ADDRESS",
                         help="run the frames on this Dask distributed scheduler (e.g. tcp://host:8786)")
        cmd.add_argument("--overwrite", action="store_true",
                         help="replace an output directory that holds a different run")
        cmd.add_argument("--pushout", choices=PUSHOUTS, default=None,
                         help="exact: against the deformed body mesh (default); kdsm: by the body's distance "
                              "carried by the KDSM (the paper's, faster)")
    sub.add_parser("scenes", help="list the built-in scenes")
    return p


def _frame_list(start, stop, total: int) -> list[int]:
    start = 0 if start is None else start
    stop = total if stop is None else stop
    if start < 0 or start >= total or stop <= start:
        raise KdsmError(f"--frames: {start}:{stop} is outside the animation's frames 0:{total}")
    return list(range(start, min(stop, total)))


def _build_scene(name: str, scale: float, seed: int = 0):
    from kdsm import scenes

    if name not in scenes.names():
        raise KdsmError(f"unknown scene '{name}' (built-in scenes: {', '.join(scenes.names())})")
    return scenes.build(name, scale=scale, seed=seed)


def _summary(stats: dict, out: Path) -> str:
    c = stats["counts"]
    fr = stats["frames"]
    worst_len = max(f["max_length_error"] for f in fr)
    worst_pen = max(f["max_penetration"] for f in fr)
    # The hair stage: the kinematic step, or the style blend of a blendshape run.
    stage = "styles" if "styles" in fr[0]["time_s"] else "kinematic"
    kin = sum(f["time_s"][stage] for f in fr) / len(fr)
    what = "style blend" if stage == "styles" else "kinematic step"
    return (f"{stats['scene']}: {c['strands']:,} strands, {c['particles']:,} particles, KDSM {c['kdsm_vertices']:,} "
            f"vertices / {c['kdsm_tets']:,} tets; {len(fr)} frames, {what} {kin:.3f} s/frame; "
            f"max length error {worst_len:.1e}, max penetration {worst_pen:.1e} m -> {out}")


def _water_scenes() -> list[str]:
    from kdsm import scenes

    return scenes.water_names()


def _whale_drag(sf, value: str) -> None:
    """--whale-drag off|on|STRENGTH over a scene file's [hairless] strength."""
    if value == "on":
        return
    if value == "off":
        sf.hairless["strength"] = [(0.0, 0.0)]
        return
    try:
        k = float(value)
    except ValueError:
        raise KdsmError(f"--whale-drag: expected 'off', 'on' or a strength in 1/s, got {value!r}") from None
    if not (k >= 0 and k < float("inf")):
        raise KdsmError(f"--whale-drag: expected a non-negative strength in 1/s, got {value!r}")
    sf.hairless["strength"], sf.hairless["enabled"] = [(0.0, k)], [(0.0, 1.0)]


def _run_file(sf, args, frames, out: Path) -> int:
    """Runs a validated scene file through the run driver (kdsm.driver) and prints one line."""
    from kdsm import driver

    job = driver.job(sf)
    if job.kind in ("water", "coupled"):
        if (args.workers or 1) > 1 or args.scheduler:
            raise KdsmError(f"{sf.path}: a {job.kind} run is sequential in time (each frame needs the one before): "
                            "drop --workers/--scheduler")
        total = job.scene.frames if job.kind == "water" else min(job.scene.water.frames, job.spec.body.frame_count)
        n = driver.frame_count(sf, total, frames)
        if job.kind == "water":
            from kdsm import water

            stats = water.run_water(job.scene, out, frames=n, forcing=job.forcing, extra_stats=job.extra_stats,
                                    overwrite=args.overwrite, previews=sf.preview_pngs if sf.preview else 0,
                                    width=sf.width, height=sf.height)
            print(water.summary(stats, out))
        else:
            from kdsm import coupling

            stats = coupling.run_coupled(job.scene, out, frames=n, previews=sf.preview_pngs if sf.preview else 0,
                                         width=sf.width, height=sf.height, overwrite=args.overwrite)
            print(coupling.summary(stats, out))
        return 0
    from kdsm import dynamics
    from kdsm.pipeline import RunOptions, run

    spec = job.spec
    try:
        dynamics.config(spec.body.extras, sf.hair_mode)
    except KdsmError as e:
        raise KdsmError(f"{sf.path}: {e} (scene '{sf.builtin or job.name}')") from None
    total = spec.body.frame_count
    if frames is not None:
        frame_list = _frame_list(frames[0], frames[1], total)
    elif sf.start is not None or sf.end is not None:
        frame_list = _frame_list(sf.start, None if sf.end is None else sf.end + 1, total)
    else:
        frame_list = None
    options = RunOptions(frames=frame_list, cell_size=sf.cell_size, thickness=sf.thickness, repair=sf.repair,
                         preview=sf.preview, preview_pngs=sf.preview_pngs, width=sf.width, height=sf.height,
                         mode=sf.hair_mode, pushout=args.pushout or sf.pushout, velocities=sf.velocities)
    if spec.build_kdsm is not None:
        options.extra["build_kdsm"] = spec.build_kdsm
    options.workers, options.scheduler, options.overwrite = args.workers, args.scheduler, args.overwrite
    stats = run(job.name, spec.body, spec.groom, out, options, kdsm_cell_size=spec.kdsm_cell_size)
    print(_summary(stats, out))
    return 0


def _list_scenes() -> None:
    """`kdsm scenes`: each built-in scene, its default size and the paper-scale command."""
    from kdsm import scenes

    for n in scenes.names() + scenes.water_names() + scenes.coupled_names():
        print(f"{n:16s} {scenes.describe(n)}")
        size = scenes.default_size(n)
        if size:
            print(f"{'':16s}   demo default: {size}")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="kdsm: %(message)s")
    try:
        from kdsm import scenes

        if args.command == "scenes":
            _list_scenes()
            return 0
        if args.command == "run":
            from kdsm.scene import load_scene_file

            sf = load_scene_file(args.scene_file)
            return _run_file(sf, args, args.frames, args.out or sf.out_dir or Path("out") / sf.path.stem)
        out = args.out or Path("out") / args.scene
        frames = None if args.frames is None else (0, args.frames)
        if args.whale_drag is not None and args.scene != "whale-breach":
            raise KdsmError(f"--whale-drag: only the whale-breach scene has hairless KDSM drag, not {args.scene!r}")
        if args.scene in scenes.file_names():
            sf = scenes.scene_file(args.scene, scale=args.scale)
            sf.preview = sf.preview and not args.no_preview
            if args.whale_drag is not None:
                _whale_drag(sf, args.whale_drag)
            return _run_file(sf, args, frames, out)
        if args.scene in _water_scenes():
            from kdsm import water

            ws = scenes.build_water(args.scene, args.scale if args.scale is not None else scenes.demo_scale(args.scene))
            print(water.summary(water.run_water(ws, out, frames=args.frames, overwrite=args.overwrite,
                                                previews=0 if args.no_preview else 4,
                                                **scenes.water_run_options(ws)), out))
            return 0
        from kdsm.pipeline import RunOptions, run

        scale = args.scale if args.scale is not None else scenes.demo_scale(args.scene)
        spec = _build_scene(args.scene, scale)
        options = RunOptions(frames=None if frames is None else _frame_list(0, args.frames, spec.body.frame_count),
                             preview=not args.no_preview, workers=args.workers, scheduler=args.scheduler,
                             overwrite=args.overwrite, pushout=args.pushout or "exact")
        if spec.build_kdsm is not None:
            options.extra["build_kdsm"] = spec.build_kdsm
        stats = run(spec.name, spec.body, spec.groom, out, options, kdsm_cell_size=spec.kdsm_cell_size)
        print(_summary(stats, out))
        return 0
    except KdsmError as e:
        print(f"kdsm: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("kdsm: interrupted; no partial output was left", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
