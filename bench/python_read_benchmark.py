#!/usr/bin/env python3
"""Reading the 10^7-sample benchmark CSV: the C++ reader against shearrev.read from Python.

Usage (after a build with the Python module and the benchmarks, e.g. the release preset):
    /usr/bin/python3 bench/python_read_benchmark.py build/release [repeats]

The C++ figure is bench_reversal_pipeline's BM_ReadOnly/csv (io::read_any of the two channels
the bundled profile reads, Google Benchmark, real time per read); that program also writes the
file (<tmp>/shearrev_bench_1e7_2ch.csv: 1.01e7 samples per channel, no time column, as a DAQ
writes it) when it is missing. The Python figure is the median of `repeats` calls of
shearrev.read(path, channels=[...]) in this process (time.perf_counter). Both read the same
file with the same channels; the target is a ratio <= 1.2 (issue 15). It prints both times,
the ratio, and checks that the arrays are views of the reader's buffers (no copy).
"""
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time


def main():
    build = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "build/release").resolve()
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    sys.path.insert(0, str(build / "python"))
    import numpy as np
    import shearrev

    source = pathlib.Path(__file__).resolve().parents[1]
    profile = shearrev.Profile.load(source / "calibration/ares_g2_cone25mm_0.1rad.toml")
    channels = profile.required_channels
    path = pathlib.Path(tempfile.gettempdir()) / "shearrev_bench_1e7_2ch.csv"

    bench = build / "bench/bench_reversal_pipeline"
    done = subprocess.run(
        [str(bench), "--benchmark_filter=BM_ReadOnly/csv", "--benchmark_format=json",
         f"--benchmark_repetitions={repeats}", "--benchmark_report_aggregates_only=true"],
        capture_output=True, text=True, check=True)
    report = json.loads(done.stdout)
    median = [b for b in report["benchmarks"] if b.get("aggregate_name") == "median"][0]
    unit = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9, "s": 1.0}[median["time_unit"]]
    cpp_s = median["real_time"] * unit

    shearrev.read(path, channels=channels)  # page cache warm, as for the C++ repetitions
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        data = shearrev.read(path, channels=channels)
        times.append(time.perf_counter() - start)
        del data
    python_s = statistics.median(times)

    data = shearrev.read(path, channels=channels)
    torque = data[0][channels[0]]
    a, b = torque.values, torque.values
    views = np.shares_memory(a, b) and not a.flags.owndata
    print(f"file: {path} ({path.stat().st_size / 1e6:.0f} MB, {torque.count} samples per "
          f"channel, channels {channels})")
    print(f"C++ io::read_any (bench_reversal_pipeline BM_ReadOnly/csv, median of {repeats}): "
          f"{cpp_s * 1e3:.0f} ms")
    print(f"Python shearrev.read (median of {repeats}: "
          f"{', '.join(f'{t * 1e3:.0f}' for t in times)} ms): {python_s * 1e3:.0f} ms")
    print(f"ratio Python / C++: {python_s / cpp_s:.3f} (target <= 1.2)")
    print(f"channel values are views of the reader's buffer (no copy): {views}")
    return 0 if views else 1


if __name__ == "__main__":
    sys.exit(main())
