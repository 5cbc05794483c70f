"""Run every benchmark script in this folder (sorted by name), each in its own process.

    python benchmarks/run_all.py [--quick]

``--quick`` is passed on to every script. Exits non-zero if any script fails.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

HERE = Path(__file__).resolve().parent
SKIP = {Path(__file__).name, "__init__.py", "timers.py"}


def scripts() -> list[Path]:
    """The benchmark scripts: every ``*.py`` here except this runner, ``__init__.py`` and the shared
    ``timers.py``."""
    return sorted(
        path for path in HERE.glob("*.py") if path.name not in SKIP and not path.name.startswith("_")
    )


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="run every benchmark script in benchmarks/")
    parser.add_argument("--quick", action="store_true", help="pass --quick to every script (fewer repeats)")
    args = parser.parse_args(argv)
    failed = []
    for script in scripts():
        print(f"# {script.name}\n", flush=True)
        start = time.perf_counter()
        command = [sys.executable, str(script), *(["--quick"] if args.quick else [])]
        returncode = subprocess.run(command, check=False).returncode
        status = "ok" if returncode == 0 else f"FAILED (exit code {returncode})"
        print(f"\n({script.name}: {status}, {time.perf_counter() - start:.1f} s)\n", flush=True)
        if returncode != 0:
            failed.append(script.name)
    if failed:
        print(f"failed benchmarks: {', '.join(failed)}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
