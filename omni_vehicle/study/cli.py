"""``omni-vehicle sweep STUDY.yaml --out DIR [--workers N] [--scheduler ADDRESS]``."""

from __future__ import annotations

import argparse
import sys


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="omni-vehicle sweep",
        description="Run a design study (docs/studies.md): every case of STUDY.yaml through the "
        "offline closed loop, on a local Dask cluster or an existing one; write results.csv, "
        "sweep.md, sweep.json and figures to DIR. A rerun with the same DIR resumes.",
    )
    p.add_argument("study", help="study YAML file")
    p.add_argument("--out", required=True, help="output directory (created; reruns resume)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: all cores; 0 = in this process)")
    p.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point; 0 on success, 2 with one ``error:`` line for a bad study or output dir."""
    from omni_vehicle.study.spec import StudyError
    from omni_vehicle.study.sweep import run_sweep

    opts = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        result = run_sweep(opts.study, opts.out, workers=opts.workers,
                           scheduler=opts.scheduler,
                           progress=not opts.no_progress and sys.stderr.isatty())
    except StudyError as exc:
        print(f"omni-vehicle sweep: error: {exc}", file=sys.stderr)
        return 2
    where = f"{result.workers} Dask worker(s)" if result.workers else "this process"
    print(f"omni-vehicle sweep: {result.n_cases} cases ({result.batches_run} batch(es) run on "
          f"{where}, {result.batches_skipped} already done), {result.failed} not ok, "
          f"{result.wall_s:.1f} s")
    for name in ("results.csv", "sweep.md", "sweep.json"):
        if name in result.files:
            print(f"  {result.files[name]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
