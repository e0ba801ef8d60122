"""Errors reach Python as shearrev.Error (a ValueError) with the library's one-line message."""
import pytest
import shearrev

from conftest import CONE_PROFILE, EXAMPLE


def test_shearrev_error_is_a_value_error():
    assert issubclass(shearrev.Error, ValueError)


def test_a_missing_file_raises_an_error_naming_it(tmp_path):
    missing = tmp_path / "nope.csv"
    with pytest.raises(shearrev.Error) as e:
        shearrev.read(missing)
    assert str(missing) in str(e.value) and "\n" not in str(e.value)
    assert e.value.code in ("not_found", "io")


def test_a_broken_profile_raises_an_error_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(CONE_PROFILE.read_text().replace("radius_m = ", "radius_m = -"))
    with pytest.raises(shearrev.Error, match="radius_m"):
        shearrev.Profile.load(bad)


def test_an_unknown_option_lists_the_options_there_are():
    trace = shearrev.calibrate(shearrev.read(EXAMPLE), shearrev.Profile.load(CONE_PROFILE))
    with pytest.raises(shearrev.Error, match="steady_fraction") as e:
        shearrev.reversal(trace, eta0=0.98, steady_fractoin=0.1)
    assert e.value.code == "invalid_argument"


def test_a_bad_option_value_names_the_option_and_the_rule():
    trace = shearrev.calibrate(shearrev.read(EXAMPLE), shearrev.Profile.load(CONE_PROFILE))
    with pytest.raises(shearrev.Error, match="steady_fraction"):
        shearrev.reversal(trace, eta0=0.98, steady_fraction=0.9)
    with pytest.raises(shearrev.Error, match="rate_normalisation"):
        shearrev.reversal(trace, eta0=0.98, rate_normalisation="sideways")
    with pytest.raises(shearrev.Error, match="lag_correction"):
        shearrev.reversal(trace, eta0=0.98, lag_correction="no")
    with pytest.raises(shearrev.Error, match="eta0"):
        shearrev.reversal(trace, eta0=-1.0)


def test_no_eta0_and_no_solvent_model_says_what_to_pass():
    trace = shearrev.calibrate(shearrev.read(EXAMPLE), shearrev.Profile.load(CONE_PROFILE))
    with pytest.raises(shearrev.Error, match="eta0"):
        shearrev.reversal(trace)


def test_a_missing_channel_lists_the_channels_of_the_block():
    block = shearrev.read(EXAMPLE)[0]
    with pytest.raises(shearrev.Error, match="torque_V"):
        block["no such channel"]


def test_a_block_out_of_range_is_an_error_not_a_crash():
    data = shearrev.read(EXAMPLE)
    with pytest.raises(shearrev.Error, match="out of range"):
        shearrev.calibrate(data, shearrev.Profile.load(CONE_PROFILE), block=3)


def test_a_bad_simulation_key_names_the_key():
    with pytest.raises(shearrev.Error, match="n_particels"):
        shearrev.simulate({"n_particels": 40})
