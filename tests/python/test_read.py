"""shearrev.read, Dataset/Block/Channel: every format, NumPy views without copies, units."""
import gc

import numpy as np
import pytest
import shearrev

from conftest import EXAMPLE, SHARED_FORMATS, require_shared


def test_the_module_reports_the_library_version():
    assert shearrev.__version__.count(".") == 2


def test_reading_the_bundled_example_gives_one_block_of_si_channels():
    data = shearrev.read(EXAMPLE)
    assert data.format == "csv" and len(data) == 1
    block = data[0]
    assert set(block.channel_names) >= {"torque_V", "strain_V"}
    torque = block["torque_V"]
    assert torque.unit == "V"
    assert torque.values.dtype == np.float64 and torque.values.shape == (torque.count,)
    lines = EXAMPLE.read_text().splitlines()
    assert torque.count == sum(not line.startswith("#") for line in lines) - 1  # less the header
    time = torque.time
    # an explicit time column [s] (a view too) or a uniform (t0, dt) base
    if isinstance(time, tuple):
        assert time[1] == pytest.approx(1 / 5000)
    else:
        assert time.shape == torque.values.shape
        assert np.diff(time).mean() == pytest.approx(1 / 5000, rel=1e-9)
    assert block.properties["temperature_C"] == "20"


def test_channel_values_are_read_only_views_of_one_buffer_not_copies():
    data = shearrev.read(EXAMPLE)
    a = data[0]["torque_V"].values
    b = data[0]["torque_V"].values
    assert np.shares_memory(a, b)
    assert not a.flags.owndata and not a.flags.writeable
    with pytest.raises(ValueError):
        a[0] = 1.0


def test_a_view_keeps_the_dataset_alive_after_the_dataset_is_gone():
    values = shearrev.read(EXAMPLE)[0]["strain_V"].values
    expected = values.copy()
    gc.collect()
    junk = [np.ones(10000) for _ in range(50)]  # reuse freed memory if any was freed
    assert np.array_equal(values, expected) and len(junk) == 50


def test_reading_with_one_or_every_thread_gives_the_same_samples(tmp_path):
    # 10 MB of CSV: above the reader's 4 MB chunk, so threads=0 really parses in chunks.
    rng = np.random.default_rng(16)
    values = rng.normal(size=(400000, 2))
    path = tmp_path / "big.csv"
    np.savetxt(path, values, delimiter=",", header="a [V],b [V]", comments="", fmt="%.17g")
    one = shearrev.read(path, threads=1)[0]
    every = shearrev.read(path, threads=0)[0]
    for name in ("a", "b"):
        assert np.array_equal(one[name].values, every[name].values)
    assert np.array_equal(one["a"].values, values[:, 0])


def test_reading_a_subset_of_channels_leaves_the_others_undecoded():
    data = shearrev.read(EXAMPLE, channels=["torque_V"])
    assert data[0]["torque_V"].decoded
    strain = data[0]["strain_V"]
    assert not strain.decoded and strain.values is None and strain.count > 0


@pytest.mark.parametrize("extension", ["csv", "lvm", "tdms", "h5"])
def test_every_writable_format_reads_back_the_same_samples(tmp_path, extension):
    data = shearrev.read(EXAMPLE)
    path = tmp_path / f"copy.{extension}"
    shearrev.write(data, path)
    again = shearrev.read(path)
    for name in ("torque_V", "strain_V"):
        np.testing.assert_allclose(again[0][name].values, data[0][name].values, rtol=1e-9)


@pytest.mark.parametrize("relative", [
    "trios/hermes_ARESG2_freqsweep_TTS_150to-40C_LIMS.txt",
    "antonpaar/rheocompass_12T_viscosity_curves_cp1252.txt",
    "antonpaar/rheocompass_LO80C_utf16le.txt",
    "lvm/multi_time_column.lvm",
    "tdms/big_endian.tdms",
])
def test_real_instrument_files_of_every_vendor_format_read_into_arrays(relative):
    path = SHARED_FORMATS / relative
    require_shared(path)
    data = shearrev.read(path)
    assert len(data.blocks) >= 1
    decoded = [c for b in data.blocks for c in b.channels if c.decoded]
    assert decoded, "no decoded channel"
    for c in decoded:
        assert c.values.shape == (c.count,)


def test_the_reptate_reader_is_reached_from_python(tmp_path):
    path = tmp_path / "curve.osc"
    path.write_text("T=25;mw=100\nw G' G''\n0.1 1.0 2.0\n1.0 10.0 20.0\n10 100 200\n")
    data = shearrev.read(path)
    assert data.format == "reptate"
    assert data[0].properties["temperature_C"] == "25"
    assert np.array_equal(data[0]["w"].values, [0.1, 1.0, 10.0])


def test_a_dataset_from_arrays_copies_them_into_one_block():
    t = np.arange(5) * 0.5
    data = shearrev.Dataset.from_arrays({"t": t, "stress": t * 2}, units={"stress": "Pa"},
                                        time="t", properties={"temperature_C": 25})
    assert data[0]["stress"].unit == "Pa"
    assert np.array_equal(data[0]["stress"].time, t)
    assert not np.shares_memory(data[0]["t"].values, t)
    assert data[0].properties["temperature_C"] == "25"
