"""Run the benchmark scripts in this folder (sorted by name), each in its own process, with progress.

    python benchmarks/run_all.py            # every script, full size (tens of minutes on 2 cores)
    python benchmarks/run_all.py --quick    # the QUICK scripts with --quick: under a minute
    python benchmarks/run_all.py --quick --all   # every script with --quick (fewer repeats each)

Each script's output is passed through as it comes; while a script runs, a progress line is printed
every PROGRESS_SECONDS (some scripts compute for minutes before their first table), and at the end
of each its status and wall time. Exits non-zero if any script fails.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKIP = {Path(__file__).name, "__init__.py", "timers.py", "workloads.py"}
#: The scripts of ``--quick`` (``make bench-quick``): under a minute even on a busy 2-core machine
#: (timing.py --quick: 44 s wall, about 15 s CPU, at load average 10).
QUICK = ("timing.py",)
PROGRESS_SECONDS = 15.0


def scripts() -> list[Path]:
    """The benchmark scripts: every ``*.py`` here except this runner, ``__init__.py`` and the shared
    ``timers.py``."""
    return sorted(
        path for path in HERE.glob("*.py") if path.name not in SKIP and not path.name.startswith("_")
    )


def run_script(script: Path, quick: bool) -> int:
    """Run one script, printing a progress line every PROGRESS_SECONDS; its exit code."""
    command = [sys.executable, str(script), *(["--quick"] if quick else [])]
    start = time.perf_counter()
    with subprocess.Popen(command) as process:
        while True:
            try:
                return process.wait(timeout=PROGRESS_SECONDS)
            except subprocess.TimeoutExpired:
                elapsed = time.perf_counter() - start
                print(f"[run_all] {script.name} still running ({elapsed:.0f} s)", file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="run the benchmark scripts in benchmarks/")
    parser.add_argument(
        "--quick", action="store_true", help=f"only {', '.join(QUICK)}, each with --quick (under a minute)"
    )
    parser.add_argument("--all", action="store_true", help="with --quick: every script, each with --quick")
    args = parser.parse_args(argv)
    chosen = [s for s in scripts() if not args.quick or args.all or s.name in QUICK]
    left_out = [s.name for s in scripts() if s not in chosen]
    failed = []
    begin = time.perf_counter()
    for index, script in enumerate(chosen, start=1):
        print(f"# {script.name} ({index}/{len(chosen)})\n", flush=True)
        start = time.perf_counter()
        returncode = run_script(script, args.quick)
        status = "ok" if returncode == 0 else f"FAILED (exit code {returncode})"
        print(f"\n({script.name}: {status}, {time.perf_counter() - start:.1f} s)\n", flush=True)
        if returncode != 0:
            failed.append(script.name)
    print(f"{len(chosen)} benchmark(s) in {time.perf_counter() - begin:.1f} s", flush=True)
    if left_out:
        print(f"not run with --quick: {', '.join(left_out)} (make bench runs them all)", flush=True)
    if failed:
        print(f"failed benchmarks: {', '.join(failed)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
