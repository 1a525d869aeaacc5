"""Running frames: serially, on a local process pool, or on a Dask distributed cluster.

Each executor runs `frames.run_frame(ctx, run_dir, frame)` for the frames still to do. The
frame context (KDSM, embedding, groom, body) travels once to each worker, not per frame.
Workers of a Dask cluster must see `run_dir` (a shared file system on a farm).
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable

from kdsm.errors import KdsmError
from kdsm.frames import FrameContext, run_frame

# Set in each pool worker by `_init_worker`.
_WORKER_CTX: FrameContext | None = None


def _init_worker(ctx: FrameContext, rayon_threads: int) -> None:
    global _WORKER_CTX
    # Before the engine's first parallel loop: split the cores between the workers.
    os.environ["RAYON_NUM_THREADS"] = str(rayon_threads)
    _WORKER_CTX = ctx


def _pool_frame(run_dir: str, frame: int) -> dict:
    return run_frame(_WORKER_CTX, run_dir, frame)


def default_workers(particles: int, frames: int) -> int:
    """Processes for a local run: one per core when there is enough work to repay starting
    them (about a million particle-frames), else one (in this process)."""
    cores = os.cpu_count() or 1
    if frames < 2 or particles * frames < 1_000_000:
        return 1
    return max(1, min(cores, frames))


def run_frames(ctx: FrameContext, run_dir: str, frames: Iterable[int], *, workers: int = 1,
               scheduler: str | None = None, on_done: Callable[[dict], None] | None = None) -> list[dict]:
    """Runs `frames` and returns their stats (in completion order); `on_done` sees each."""
    frames = list(frames)
    done: list[dict] = []

    def finish(stats: dict) -> None:
        done.append(stats)
        if on_done is not None:
            on_done(stats)

    if not frames:
        return done
    if scheduler is not None:
        _run_dask(ctx, run_dir, frames, scheduler, finish)
    elif workers <= 1:
        for f in frames:
            finish(run_frame(ctx, run_dir, f))
    else:
        _run_pool(ctx, run_dir, frames, workers, finish)
    return done


def _run_pool(ctx, run_dir, frames, workers, finish) -> None:
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    threads = max(1, (os.cpu_count() or 1) // workers)
    # Spawned, not forked: the parent may already run the engine's thread pool.
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=spawn, initializer=_init_worker,
                             initargs=(ctx, threads)) as pool:
        futures = [pool.submit(_pool_frame, str(run_dir), f) for f in frames]
        try:
            for fut in as_completed(futures):
                finish(fut.result())
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def _run_dask(ctx, run_dir, frames, scheduler, finish) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:  # pragma: no cover - dask is a dependency
        raise KdsmError("--scheduler: dask.distributed is not installed") from None
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as e:
        raise KdsmError(f"--scheduler: cannot reach the Dask scheduler at {scheduler} ({e})") from None
    try:
        shared = client.scatter(ctx, broadcast=True)
        futures = [client.submit(run_frame, shared, str(run_dir), f, pure=False) for f in frames]
        for fut in as_completed(futures):
            finish(fut.result())
    finally:
        client.close()
