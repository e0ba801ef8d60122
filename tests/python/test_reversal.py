"""shearrev.calibrate and shearrev.reversal against `shearrev reversal` on the same file."""
import numpy as np
import pytest
import shearrev

from conftest import (CONE_PROFILE, DIRECT_PROFILE, EXAMPLE, assert_same_json, load_json,
                      run_cli)


@pytest.fixture(scope="module")
def example_trace():
    data = shearrev.read(EXAMPLE)
    return shearrev.calibrate(data, shearrev.Profile.load(CONE_PROFILE))


@pytest.fixture(scope="module")
def example_result(example_trace):
    return shearrev.reversal(example_trace, eta0=0.98)


def test_the_python_read_off_equals_the_cli_summary_json_to_1e_12(tmp_path, example_result):
    # The CLI is given the same relative paths, so inputs[].path and provenance.profile agree.
    run_cli("reversal", EXAMPLE, "--profile", CONE_PROFILE, "--eta0", "0.98", "--out", tmp_path)
    cli = load_json(tmp_path / EXAMPLE.stem / "summary.json")
    assert_same_json(example_result.to_dict(), cli, rel=1e-12)
    assert example_result.eta_rev_csv() == (tmp_path / EXAMPLE.stem / "eta_rev.csv").read_text()


def test_options_by_their_library_names_equal_the_cli_flags(tmp_path, example_trace):
    python = shearrev.reversal(example_trace, eta0=0.98, rate_normalisation="nominal",
                               lag_correction=False, hydro_window_min_strain=0.02,
                               hydro_window_max_strain=0.25, steady_fraction=0.15)
    run_cli("reversal", EXAMPLE, "--profile", CONE_PROFILE, "--eta0", "0.98",
            "--rate-normalisation", "nominal", "--no-lag-correction", "--hydro-window", "0.02",
            "0.25", "--steady-fraction", "0.15", "--out", tmp_path)
    assert_same_json(python.to_dict(), load_json(tmp_path / EXAMPLE.stem / "summary.json"))


def test_the_read_off_recovers_the_truth_of_the_bundled_example(example_result):
    # material_window truth of data/example/silica_reversal_2per_s.truth.json: eta_H = 20.000,
    # eta_C = 29.9999; the noise of the file gives standard errors of ~0.02, so 3 of them bound
    # the error of the mean (an independent check: the truth comes from the generator's law).
    truth = load_json(EXAMPLE.with_suffix(".truth.json"))["material_window"]
    s = example_result.summary
    assert abs(s["eta_H"] - truth["eta_H"]) < 3 * s["eta_H_stderr"] + 1e-3
    assert abs(s["eta_C"] - truth["eta_C"]) < 3 * s["eta_C_stderr"] + 1e-3


def test_records_curves_and_masks_have_the_shapes_of_the_trace(example_trace, example_result):
    r = example_result
    assert len(r.reversals) == 3
    first = r.reversals[0]
    assert first.index == 1 and first.used
    assert first.eta_H == pytest.approx(r.to_dict()["reversals"][0]["eta_H"], rel=0, abs=0)
    assert first.window_start_strain >= 0.01
    assert isinstance(first.warnings, list)
    assert {c.rate_sign for c in r.curves} == {1, -1}
    for c in r.curves:
        n = len(c)
        assert c.strain.shape == c.eta_rev.shape == c.eta_rev_stderr.shape == (n,)
        assert np.all(np.diff(c.strain) > 0)
    assert r.masked.dtype == np.bool_ and r.masked.shape == example_trace.time_s.shape
    assert 0 < r.masked.sum() < r.masked.size


def test_the_calibrated_trace_is_si_arrays_and_its_diagnostics(example_trace):
    t = example_trace
    n = len(t)
    assert t.time_s.shape == t.stress_Pa.shape == t.strain.shape == (n,)
    assert np.all(np.diff(t.time_s) > 0)
    # triangle strain of peak-to-peak 10, centred: |strain| <= 5 (+ noise)
    assert 4.9 < np.abs(t.strain).max() < 5.2
    assert t.mask.dtype == np.bool_ and t.mask[0] and not t.mask[n // 2]
    d = t.to_dict()
    assert d["drift_removed"] is True and d["has_baseline_before"] is True
    assert d["torque_offset_V"] == pytest.approx(0.0125, abs=1e-3)  # the generator's offset


def test_a_trace_made_from_arrays_is_read_off_with_a_direct_profile(example_trace):
    data = shearrev.Dataset.from_arrays(
        {"time_s": example_trace.time_s, "stress_Pa": example_trace.stress_Pa,
         "strain": example_trace.strain}, units={"time_s": "s", "stress_Pa": "Pa"},
        time="time_s")
    profile = shearrev.Profile.load(DIRECT_PROFILE)
    result = shearrev.reversal(shearrev.calibrate(data, profile), eta0=0.98)
    assert result.summary["eta_H"] == pytest.approx(20.0, rel=0.01)
    assert result.to_dict()["inputs"][0]["sha256"] == ""


def test_synthetic_traces_carry_the_cli_truth_and_read_off_to_it(tmp_path):
    options = dict(shear_rate_1_per_s=1.0, legs=3, sample_rate_hz=2000.0, seed=7,
                   torque_noise_V=0.001, strain_noise_V=0.0002)
    profile = shearrev.Profile.load(CONE_PROFILE)
    synth = shearrev.synth_reversal(profile, **options)
    run_cli("synth", "reversal", "--profile", CONE_PROFILE, "--rate", 1, "--legs", 3,
            "--sample-rate", 2000, "--seed", 7, "--torque-noise-V", 0.001, "--strain-noise-V",
            0.0002, "--out", tmp_path / "s.csv", "--truth", tmp_path / "t.json")
    cli_truth = load_json(tmp_path / "t.json")
    cli_truth["data_file"] = ""
    assert_same_json(synth.truth, cli_truth)
    cli_data = shearrev.read(tmp_path / "s.csv")
    for name in ("torque_V", "strain_V"):
        # the CSV holds 10 significant digits
        np.testing.assert_allclose(cli_data[0][name].values, synth.dataset[0][name].values,
                                   rtol=1e-9, atol=1e-12)
    result = shearrev.reversal(shearrev.calibrate(synth.dataset, profile), eta0=0.98)
    material = synth.truth["material_window"]
    assert abs(result.summary["eta_H"] - material["eta_H"]) < 0.01 * material["eta_H"]


def test_every_read_off_option_is_accepted_by_its_library_name_and_recorded(example_trace):
    # The names are summary.json's provenance.options (ReversalOptions::visit): each one is a
    # keyword, and a value given comes back in provenance.options (so none is dropped).
    defaults = shearrev.reversal(example_trace, eta0=0.98).to_dict()["provenance"]["options"]
    changed = {"steady_fraction": 0.12, "rate_mask_fraction": 0.9,
               "measured_rate_mask_fraction": 0.25, "max_rate_relative_error": 0.06,
               "corrected_lag_mask_time_constants": 2.0, "lag_mask_time_constants": 6.0,
               "remove_stress_offset": False, "rate_group_tolerance": 0.1,
               "short_leg_fraction": 0.8, "window_start_warn_strain": 0.06,
               "grid_points_per_decade": 40, "min_blocks": 20, "rate_window_s": 2e-3}
    result = shearrev.reversal(example_trace, eta0=0.98, **changed,
                               legs={"min_fit_samples": defaults["legs"]["min_fit_samples"] + 1})
    recorded = result.to_dict()["provenance"]["options"]
    for name, value in changed.items():
        assert recorded[name] == value, name
    assert recorded["legs"]["min_fit_samples"] == defaults["legs"]["min_fit_samples"] + 1
    # every other option kept its default
    for name in set(defaults) - set(changed) - {"legs"}:
        assert recorded[name] == defaults[name], name
    # and every name there is a keyword the module takes (given its default value again)
    scalar = {k: v for k, v in defaults.items() if k not in ("legs", "hydro_window_strain")}
    again = shearrev.reversal(example_trace, **scalar, legs=defaults["legs"])
    assert again.to_dict()["provenance"]["options"] == defaults
