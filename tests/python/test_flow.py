"""eta0_fit, master_curve, onset_fit: against analytic truths and the CLI on the same files."""
import math

import numpy as np
import pytest
import shearrev

from conftest import SOURCE_DIR, assert_same_json, load_json, run_cli

FLOW = SOURCE_DIR / "data/example/flow"
KELVIN = 273.15


def test_eta0_fit_of_exact_arrhenius_plateaus_recovers_the_activation_temperature():
    t = np.array([15.0, 25.0, 35.0, 45.0])
    eta0 = 0.1 * np.exp(3000.0 * (1 / (t + KELVIN) - 1 / (35 + KELVIN)))
    fit = shearrev.eta0_fit(temperature_C=t, eta0_Pa_s=eta0, model="arrhenius",
                            reference_temperature_C=35.0)
    # Arrhenius is solved in closed form (linear in ln eta0): exact data give the law back to
    # rounding (1e-9 is far above double rounding, far below any fitting error).
    assert fit.parameters["Ea_over_R_K"]["value"] == pytest.approx(3000.0, rel=1e-9)
    assert fit.eta0_at(35.0) == pytest.approx(0.1, rel=1e-9)


def test_eta0_fit_of_the_bundled_solvent_curves_equals_the_cli(tmp_path):
    files = sorted(FLOW.glob("solvent_*.csv"))
    curves = [c for f in files for c in shearrev.flow_curves(shearrev.read(f))]
    fit = shearrev.eta0_fit(curves, model="arrhenius")  # plateau="auto", as the CLI's default
    run_cli("eta0", *files, "--model", "arrhenius", "--out", tmp_path)
    cli = load_json(tmp_path / "summary.json")
    # Everything summary.json holds but provenance (the CLI's inputs and options): the same
    # chain (merge, flag, selected plateau, fit) of the same library, so to 1e-12.
    del cli["provenance"]
    assert_same_json(fit.to_dict(), cli, rel=1e-12)
    assert fit.parameters["Ea_over_R_K"]["value"] == cli["parameters"]["Ea_over_R_K"]["value"]
    # README's figure for these files: E_a/R 2999 +- 5 K (truth 3000 K)
    assert abs(fit.parameters["Ea_over_R_K"]["value"] - 3000.0) < 3 * 5.0


def test_eta0_fit_with_the_offset_plateau_and_given_temperatures_equals_the_cli(tmp_path):
    files = sorted(FLOW.glob("solvent_*.csv"))
    # the files' own temperatures, given again in block order (as --temperatures does)
    temperatures = [15.0, 25.0, 35.0, 45.0]
    curves = [c for f, t in zip(files, temperatures)
              for c in shearrev.flow_curves(shearrev.read(f), temperatures=[t + 1.0])]
    fit = shearrev.eta0_fit(curves, model="arrhenius", plateau="offset")
    run_cli("eta0", *files, "--model", "arrhenius", "--plateau", "offset", "--temperatures",
            ",".join(str(t + 1.0) for t in temperatures), "--out", tmp_path)
    cli = load_json(tmp_path / "summary.json")
    del cli["provenance"]
    assert_same_json(fit.to_dict(), cli, rel=1e-12)
    assert [s["temperature_C"] for s in fit.to_dict()["states"]] == [16.0, 26.0, 36.0, 46.0]


def test_a_wrong_number_of_block_temperatures_raises_the_library_error():
    data = shearrev.read(sorted(FLOW.glob("solvent_*.csv"))[0])
    with pytest.raises(shearrev.Error, match="--temperatures gives 2 temperatures"):
        shearrev.flow_curves(data, temperatures=[20.0, 30.0])


def test_master_curve_recovers_known_horizontal_shifts():
    # One master curve y = x^0.5 / (1 + x) sampled at shifted frequencies: state k is the
    # master curve at x_reduced = aT x with log10 aT = -0.5 k (exact, no noise).
    x = np.logspace(-2, 2, 25)
    master = lambda xr: np.sqrt(xr) / (1 + xr)
    states = [{"x": x, "y": master(10 ** (-0.5 * k) * x), "temperature_C": 20.0 + 10 * k,
               "label": f"{20 + 10 * k} C"} for k in range(4)]
    result = shearrev.master_curve(states, reference_temperature_C=20.0,
                                   log10_uncertainty=0.01)
    # The spline master curve is smooth but not the exact law: 2e-3 decades is 10x the misfit
    # seen on this curve and 100x below the 0.5-decade steps.
    np.testing.assert_allclose(result.log10_aT, [0.0, -0.5, -1.0, -1.5], atol=2e-3)
    d = result.to_dict()
    assert len(d["states"]) == 4 and d["collapse"]["after"][0]["S"] is not None


def wyart_cates(sigma, sigma_star=10.0, phi=0.5, phi_0=0.64, phi_m=0.58):
    f = 1 - np.exp(-sigma / sigma_star)
    return (1 - phi / (f * phi_m + (1 - f) * phi_0)) ** -2


def test_onset_fit_of_an_exact_wyart_cates_curve_recovers_sigma_star():
    sigma = np.logspace(-1, 3, 40)
    fit = shearrev.onset_fit(stress_Pa=sigma, eta_r=wyart_cates(sigma), phi=0.5, n_bootstrap=20)
    p = fit.parameters
    # Noise-free data of the model itself: the optimum is the truth; 1e-4 is Ceres' default
    # function tolerance territory, far below the 20 % the starts are spread by.
    assert p["sigma_star_Pa"]["value"] == pytest.approx(10.0, rel=1e-4)
    assert p["phi_0"]["value"] == pytest.approx(0.64, rel=1e-4)
    assert p["phi_m"]["value"] == pytest.approx(0.58, rel=1e-4)
    assert fit.onset_found and 0.1 < fit.onset_stress_Pa < 100.0
    assert fit.to_dict()["wyart_cates"]["volume_fraction"] == 0.5


def test_onset_fit_of_a_flow_curve_equals_the_cli_state(tmp_path):
    path = FLOW / "susp_20C.csv"
    curve = shearrev.flow_curves(shearrev.read(path))[0]
    eta0 = 0.1 * math.exp(3000.0 * (1 / (20 + KELVIN) - 1 / (35 + KELVIN)))
    fit = shearrev.onset_fit(curve, eta0_Pa_s=eta0, phi=0.5)
    run_cli("onset", path, "--eta0", repr(eta0), "--phi", 0.5, "--out", tmp_path)
    cli = load_json(tmp_path / "summary.json")["states"][0]
    mine = fit.to_dict()
    for name, p in cli["wyart_cates"]["parameters"].items():
        assert mine["wyart_cates"]["parameters"][name]["value"] == pytest.approx(p["value"],
                                                                              rel=1e-12)
    assert mine["onset"]["onset_stress_Pa"] == pytest.approx(cli["onset"]["onset_stress_Pa"],
                                                             rel=1e-12)


def test_flow_curves_from_arrays_default_the_viscosity_to_stress_over_rate():
    c = shearrev.FlowCurve([1.0, 2.0], [0.5, 1.0], temperature_C=25.0, label="x")
    assert np.array_equal(c.viscosity_Pa_s, [2.0, 2.0]) and c.temperature_C == 25.0
