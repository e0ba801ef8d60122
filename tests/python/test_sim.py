"""shearrev.simulate: a small run with a progress callback, Ctrl-C, the CLI's summary."""
import os
import signal
import threading
import time

import numpy as np
import pytest
import shearrev

from conftest import load_json, run_cli

# 40 particles, phi = 0.45, steady shear over a short strain: about a second (data/sim's
# sweep_tiny.toml at one rate).
TINY = {"n_particles": 40, "phi": 0.45, "friction": "clm", "mu": 1.0, "kn": 1.0e4,
        "stiffness_scaling": "rate", "protocol": "steady", "shear_rate": 1.0, "strain": 0.2,
        "equilibration_strain": 0.05, "output_interval": 0.02, "blocks": 4, "seed": 1}


def test_a_small_simulation_reports_progress_and_returns_arrays():
    calls = []
    result = shearrev.simulate(TINY, progress=calls.append)
    assert calls, "progress was never called"
    fractions = [c["fraction"] for c in calls]
    assert fractions == sorted(fractions) and fractions[-1] == pytest.approx(1.0)
    samples = result.samples
    n = len(samples["strain"])
    assert n == len(calls)
    assert all(v.shape == (n,) for v in samples.values())
    flow = result.flow_curve
    assert flow["eta_r"].shape == (1,) and flow["eta_r"][0] > 1.0  # a suspension, eta_r > 1
    daq = result.virtual_daq[0]
    assert daq["stress_Pa"].unit == "Pa" and daq["time_s"].values.shape == (n,)
    d = result.to_dict()
    assert d["schema"] == "shearrev.simulation.v1" and d["steady"][0]["eta_r"] == flow["eta_r"][0]


def test_the_simulation_equals_the_cli_run_of_the_same_config(tmp_path):
    config = tmp_path / "tiny.toml"
    lines = ["[simulation]"]
    for k, v in TINY.items():
        lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v}")
    config.write_text("\n".join(lines) + "\n")
    run_cli("simulate", config, "--out", tmp_path / "out", "--no-progress")
    cli = load_json(tmp_path / "out/summary.json")
    python = shearrev.simulate(TINY).to_dict()
    # The same seed and config give the same trajectory: the steady results agree exactly
    # (same code, same arithmetic); run figures (timings) and provenance paths differ.
    assert python["steady"] == cli["steady"]
    assert python["provenance"]["options"] == cli["provenance"]["options"]


def test_ctrl_c_stops_a_running_simulation_with_keyboard_interrupt():
    long_run = dict(TINY, strain=50.0)
    started = threading.Event()

    def interrupt_soon():
        started.wait(30)
        time.sleep(0.2)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt_soon, daemon=True).start()
    begin = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        shearrev.simulate(long_run, progress=lambda p: started.set())
    stopped_after = time.perf_counter() - begin
    # The full run is 250x the 0.2 strain of TINY (about a second): minutes. It stopped at
    # the next output sample after the signal instead.
    assert stopped_after < 30.0
    # and the module is usable afterwards
    assert shearrev.simulate(TINY).flow_curve["eta_r"].shape == (1,)


def test_an_exception_in_the_progress_callback_stops_the_run_and_reaches_the_caller():
    def fail(p):
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        shearrev.simulate(TINY, progress=fail)


def test_the_simulation_writes_the_cli_files_when_asked(tmp_path):
    shearrev.simulate(TINY, out=tmp_path / "run")
    for name in ("summary.json", "samples.csv", "virtual_daq.csv", "restart.h5"):
        assert (tmp_path / "run" / name).is_file()
    np.testing.assert_allclose(
        shearrev.read(tmp_path / "run/virtual_daq.csv")[0]["stress_Pa"].values,
        shearrev.simulate(TINY).virtual_daq[0]["stress_Pa"].values, rtol=1e-11)
