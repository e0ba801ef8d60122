"""The GIL is released during reads and read-offs: Python keeps running meanwhile."""
import threading
import time

import shearrev

from conftest import CONE_PROFILE, EXAMPLE


def largest_pause_of_the_main_thread_while(work):
    """Runs work() on a thread while the main thread spins in Python, stamping the time;
    returns (duration of work, largest gap between two stamps while it ran)."""
    done = threading.Event()
    span = {}

    def worker():
        start = time.perf_counter()
        work()
        span["seconds"] = time.perf_counter() - start
        done.set()

    stamps = []
    thread = threading.Thread(target=worker)
    thread.start()
    while not done.is_set():
        stamps.append(time.perf_counter())
    thread.join()
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    return span["seconds"], max(gaps, default=span["seconds"])


def test_a_reversal_on_a_thread_leaves_the_main_thread_running():
    trace = shearrev.calibrate(shearrev.read(EXAMPLE), shearrev.Profile.load(CONE_PROFILE))
    seconds, pause = largest_pause_of_the_main_thread_while(
        lambda: [shearrev.reversal(trace, eta0=0.98) for _ in range(3)])
    # With the GIL held, the main thread would stop for the whole C++ call (pause ~ seconds
    # / 3 at least); released, it only waits for Python's switch interval (5 ms) and the
    # short Python parts of the calls. A quarter of one call bounds that with room for load.
    assert pause < 0.25 * seconds / 3, (seconds, pause)


def test_a_read_on_a_thread_leaves_the_main_thread_running():
    seconds, pause = largest_pause_of_the_main_thread_while(
        lambda: [shearrev.read(EXAMPLE) for _ in range(3)])
    assert pause < 0.25 * seconds / 3, (seconds, pause)
