"""to_pandas() of results, traces and curves (needs python3-pandas)."""
import pytest
import shearrev

from conftest import CONE_PROFILE, EXAMPLE

pd = pytest.importorskip("pandas")


def test_results_traces_and_curves_become_data_frames():
    trace = shearrev.calibrate(shearrev.read(EXAMPLE), shearrev.Profile.load(CONE_PROFILE))
    result = shearrev.reversal(trace, eta0=0.98)
    table = result.to_pandas()
    assert isinstance(table, pd.DataFrame) and len(table) == 3
    assert {"index", "eta_H", "eta_H_stderr", "eta_C", "window_start_strain"} <= set(table)
    assert table["eta_H"].tolist() == [r["eta_H"] for r in result.to_dict()["reversals"]]
    frame = trace.to_pandas()
    assert list(frame.columns) == ["time_s", "stress_Pa", "strain", "mask"]
    assert len(frame) == len(trace)
    curve = result.curves[0].to_pandas()
    assert {"strain", "eta_rev", "eta_rev_stderr"} <= set(curve) and len(curve) > 10
    block = shearrev.read(EXAMPLE)[0].to_pandas()
    assert {"torque_V", "strain_V"} <= set(block)
