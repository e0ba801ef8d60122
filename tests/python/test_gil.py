"""The GIL is released during reads and read-offs: Python keeps running meanwhile."""
import threading
import time

import pytest
import shearrev

from conftest import CONE_PROFILE


def largest_pause_of_the_main_thread_while(calls, work):
    """Runs work() `calls` times on a thread while the main thread spins in Python, stamping
    the time; returns (the shortest call [s], the largest gap between two stamps [s])."""
    done = threading.Event()
    durations = []

    def worker():
        for _ in range(calls):
            start = time.perf_counter()
            work()
            durations.append(time.perf_counter() - start)
        done.set()

    stamps = []
    thread = threading.Thread(target=worker)
    thread.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
    thread.join()
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    return min(durations), max(gaps, default=float("inf"))


@pytest.fixture(scope="module")
def big(tmp_path_factory):
    """About 10^6 samples per channel (a read and a read-off of about a second each)."""
    profile = shearrev.Profile.load(CONE_PROFILE)
    synth = shearrev.synth_reversal(profile, sample_rate_hz=50000.0, legs=4, seed=3,
                                    torque_noise_V=0.002, strain_noise_V=0.0003)
    csv = tmp_path_factory.mktemp("gil") / "big.csv"
    shearrev.write(synth.dataset, csv)
    return profile, synth.dataset, csv


# With the GIL held, the main thread would stop for a whole C++ call (a pause >= the call);
# released, it waits only for Python's switch interval (5 ms), the short Python parts of the
# calls and the scheduler of a loaded machine. Half of the shortest call (~1 s here) separates
# the two with room for that load.
def test_a_reversal_on_a_thread_leaves_the_main_thread_running(big):
    profile, dataset, _ = big
    trace = shearrev.calibrate(dataset, profile)
    shortest, pause = largest_pause_of_the_main_thread_while(
        2, lambda: shearrev.reversal(trace, eta0=0.98))
    assert pause < 0.5 * shortest, (shortest, pause)


def test_a_read_and_a_calibration_on_a_thread_leave_the_main_thread_running(big):
    profile, dataset, csv = big
    shortest, pause = largest_pause_of_the_main_thread_while(2, lambda: shearrev.read(csv))
    assert pause < 0.5 * shortest, (shortest, pause)
    shortest, pause = largest_pause_of_the_main_thread_while(
        2, lambda: shearrev.calibrate(dataset, profile))
    assert pause < 0.5 * shortest, (shortest, pause)
