"""Runs each fuzz target under atheris (libFuzzer) for a bounded time.

    python fuzz/run.py --seconds 60 [--target gltf|scene]

Each target runs in its own process with libFuzzer's limits: -max_total_time (seconds),
-timeout (a hang: one input over 10 s), -rss_limit_mb (unbounded allocation: over 2 GiB) and
-malloc_limit_mb. A crashing input is written to fuzz/crashes/; copy it to
fuzz/regressions/<target>-<name> and tests/test_bad_input_fuzz.py replays it in make test.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _child(target: str, argv: list[str]) -> None:
    import atheris

    sys.path.insert(0, str(HERE))
    with atheris.instrument_imports(include=["kdsm"]):
        import kdsm.io.gltf  # noqa: F401
        import kdsm.io.gltf_file  # noqa: F401
        import kdsm.scene  # noqa: F401
    from targets import TARGETS

    fn = TARGETS[target]
    atheris.Setup(argv, fn)
    atheris.Fuzz()


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=int, default=60, help="time per target")
    p.add_argument("--target", choices=["gltf", "scene"], action="append")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args, rest = p.parse_known_args()
    if args.child:
        _child(args.child, [sys.argv[0], *rest])
        return 0
    sys.path.insert(0, str(HERE))
    from seeds import write_seeds

    work = Path(tempfile.mkdtemp(prefix="kdsm-fuzz-corpus-"))
    seeds = write_seeds(work)
    crashes = HERE / "crashes"
    crashes.mkdir(exist_ok=True)
    failed = []
    for target in args.target or ["gltf", "scene"]:
        corpus = work / f"{target}-corpus"
        corpus.mkdir()
        cmd = [sys.executable, str(Path(__file__).resolve()), "--child", target,
               f"-max_total_time={args.seconds}", "-timeout=10", "-rss_limit_mb=2048", "-malloc_limit_mb=2048",
               "-max_len=65536", f"-artifact_prefix={crashes}/{target}-", "-print_final_stats=1",
               str(corpus), str(seeds[target])]
        print(f"fuzz: {target} for {args.seconds} s", flush=True)
        r = subprocess.run(cmd)
        if r.returncode != 0:
            failed.append(target)
    if failed:
        print(f"fuzz: crashes in {', '.join(failed)}; inputs in {crashes}", file=sys.stderr)
        return 1
    print("fuzz: no crash, hang or over-limit allocation")
    return 0


if __name__ == "__main__":
    sys.exit(main())
