// The Python module `shearrev`: the library of lib/ with NumPy arrays in and out (issue 15).
// A second front end beside apps/shearrev: every computation is the library's.
#include "apps/python/py_common.hpp"
#include "core/version.hpp"

PYBIND11_MODULE(shearrev, m) {
  namespace sp = shearrev::python;
  m.doc() = R"doc(
shearrev: shear-reversal read-off of raw rheometer DAQ traces, flow and master curves, onset
fits and an embedded critical-load-model simulator, from Python.

    import shearrev
    data = shearrev.read("data/example/silica_reversal_2per_s.csv")
    profile = shearrev.Profile.load("calibration/ares_g2_cone25mm_0.1rad.toml")
    trace = shearrev.calibrate(data, profile)
    result = shearrev.reversal(trace, eta0=0.98)
    print(result.brief_report())

SI units everywhere, stated in the names (stress_Pa, time_s, eta0_Pa_s); errors raise
shearrev.Error (a ValueError) with the library's one-line message.)doc";
  m.attr("__version__") = shearrev::kVersion;
  sp::register_error(m);
  sp::bind_data(m);
  sp::bind_reversal(m);
  sp::bind_flow(m);
  sp::bind_sim(m);
}
