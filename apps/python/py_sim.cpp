// shearrev.simulate: the critical-load-model simulator with the `shearrev simulate` config
// schema (lib/runs/sim_config.*) and run (lib/runs/sim_run.*), in memory; progress to
// a Python callable; Ctrl-C stops the run.
#include <pybind11/stl/filesystem.h>
#include <toml++/toml.h>

#include <filesystem>
#include <memory>
#include <pybind11_json/pybind11_json.hpp>
#include <string>
#include <utility>
#include <variant>

#include "apps/python/py_common.hpp"
#include "apps/python/py_types.hpp"
#include "runs/sim_config.hpp"
#include "runs/sim_run.hpp"

namespace shearrev::python {
namespace fs = std::filesystem;

namespace {

constexpr const char* kConfigName = "simulate(config)";

/// A Python value (bool, int, float, str, list / tuple / NumPy array, dict) as a TOML value;
/// the config schema itself is checked by runs::config_from_table, so this only maps types.
using TomlValue = std::variant<bool, std::int64_t, double, std::string, toml::array, toml::table>;
TomlValue toml_value(const py::handle& v, const std::string& key);

void fill_table(toml::table& table, const py::dict& d, const std::string& prefix) {
  for (const auto& [k, item] : d) {
    const std::string name = py::str(k).cast<std::string>();
    std::visit(
        [&](auto&& value) { table.insert_or_assign(name, std::forward<decltype(value)>(value)); },
        toml_value(item, prefix + name));
  }
}

TomlValue toml_value(const py::handle& v, const std::string& key) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>();
  if (py::isinstance<py::int_>(v)) return v.cast<std::int64_t>();
  if (py::isinstance<py::float_>(v)) return v.cast<double>();
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::dict>(v)) {
    toml::table table;
    fill_table(table, v.cast<py::dict>(), key + ".");
    return table;
  }
  if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v) || py::hasattr(v, "tolist")) {
    const py::object items =
        py::hasattr(v, "tolist") ? v.attr("tolist")() : py::reinterpret_borrow<py::object>(v);
    toml::array array;
    for (const auto& item : items) {
      std::visit([&](auto&& value) { array.push_back(std::forward<decltype(value)>(value)); },
                 toml_value(item, key));
    }
    return array;
  }
  raise_invalid(fmt::format("{}: key '{}' is a {}; expected a bool, number, string, list or dict",
                            kConfigName, key,
                            py::str(v.get_type().attr("__name__")).cast<std::string>()));
}

/// The config dict: tables simulation / virtual_daq / restart as in the TOML file; any other
/// top-level key means simulation.<key> (as `--set key=value` does).
toml::table config_table(const py::dict& config) {
  toml::table root;
  toml::table simulation;
  for (const auto& [k, v] : config) {
    const std::string name = py::str(k).cast<std::string>();
    const bool table = py::isinstance<py::dict>(v);
    if (name == "simulation" && table) {
      fill_table(simulation, v.cast<py::dict>(), "simulation.");
    } else if ((name == "virtual_daq" || name == "restart") && table) {
      toml::table t;
      fill_table(t, v.cast<py::dict>(), name + ".");
      root.insert_or_assign(name, std::move(t));
    } else {
      std::visit(
          [&](auto&& value) {
            simulation.insert_or_assign(name, std::forward<decltype(value)>(value));
          },
          toml_value(v, "simulation." + name));
    }
  }
  root.insert_or_assign("simulation", std::move(simulation));
  return root;
}

struct SimData {
  runs::SimRunOutput output;
  DatasetPtr virtual_daq;
};
using SimPtr = std::shared_ptr<SimData>;

template <typename F>
py::array_t<double> sample_column(const sim::RunResult& r, F&& f) {
  py::array_t<double> a(static_cast<py::ssize_t>(r.samples.size()));
  double* out = a.mutable_data();
  for (std::size_t i = 0; i < r.samples.size(); ++i) out[i] = f(r.samples[i]);
  return a;
}

py::dict samples_dict(const sim::RunResult& r) {
  py::dict d;
  d["segment"] = sample_column(r, [](const sim::RunSample& s) { return s.segment; });
  d["leg"] = sample_column(r, [](const sim::RunSample& s) { return s.leg; });
  d["segment_strain"] = sample_column(r, [](const sim::RunSample& s) { return s.segment_strain; });
  d["strain"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.strain; });
  d["time"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.time; });
  d["shear_rate"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.shear_rate; });
  d["eta_r"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.eta_r; });
  d["eta_hydro"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.eta_hydro; });
  d["eta_contact"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.eta_contact; });
  d["eta_repulsion"] =
      sample_column(r, [](const sim::RunSample& s) { return s.stress.eta_repulsion; });
  d["stress_reduced"] =
      sample_column(r, [](const sim::RunSample& s) { return s.stress.stress_reduced; });
  d["n1"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.n1; });
  d["n2"] = sample_column(r, [](const sim::RunSample& s) { return s.stress.n2; });
  d["contact_number"] =
      sample_column(r, [](const sim::RunSample& s) { return s.stress.contact_number; });
  return d;
}

py::dict flow_curve_dict(const sim::RunResult& r) {
  auto column = [&](auto&& f) {
    py::array_t<double> a(static_cast<py::ssize_t>(r.steady.size()));
    for (std::size_t i = 0; i < r.steady.size(); ++i) a.mutable_data()[i] = f(r.steady[i]);
    return a;
  };
  using S = sim::SteadyStateResult;
  py::dict d;
  d["shear_rate_reduced"] = column([](const S& s) { return s.shear_rate; });
  d["stress_reduced"] = column([](const S& s) { return s.stress_reduced; });
  d["eta_r"] = column([](const S& s) { return s.eta_r; });
  d["eta_r_stderr"] = column([](const S& s) { return s.eta_r_stderr; });
  d["eta_hydro"] = column([](const S& s) { return s.eta_hydro; });
  d["eta_contact"] = column([](const S& s) { return s.eta_contact; });
  d["eta_repulsion"] = column([](const S& s) { return s.eta_repulsion; });
  return d;
}

SimPtr run(const py::dict& config, const py::object& progress, const std::optional<fs::path>& out) {
  const toml::table root = config_table(config);
  runs::SimulationConfig c = unwrap(runs::config_from_table(root, kConfigName));
  const runs::SimRunProvenance provenance{.config_path = kConfigName};
  // Called at every output sample with the GIL released around it: reacquire it, let Python
  // handle a pending signal (Ctrl-C raises KeyboardInterrupt there), then call the user's
  // function. A Python exception from either unwinds the run (the simulator holds its state in
  // RAII objects) and reaches the caller as that exception.
  const sim::ProgressCallback callback = [&progress](const sim::Progress& p) {
    py::gil_scoped_acquire acquire;
    if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    if (progress.is_none()) return;
    py::dict d;
    d["fraction"] = p.fraction;
    d["strain_travelled"] = p.strain_travelled;
    d["steps"] = p.steps;
    d["eta_r"] = p.eta_r;
    d["shear_rate"] = p.shear_rate;
    progress(d);
  };
  auto output = without_gil(
      [&] { return runs::run_simulation(c, provenance, out.value_or(fs::path()), callback); });
  auto data = std::make_shared<SimData>();
  data->output = unwrap(std::move(output));
  data->virtual_daq = std::make_shared<Dataset>(std::move(data->output.virtual_daq));
  return data;
}

}  // namespace

void bind_sim(py::module_& m) {
  py::class_<SimData, SimPtr>(m, "SimulationResult", R"doc(
A simulation run: the samples (reduced units of lib/sim/units.hpp: strain, time in
1/gammadot0, eta_r and its parts by force type, stress_reduced = sigma a^2/F), the steady flow
curve (one row per rate), the reversal parts (direct split and the read-off of the virtual DAQ
trace), and the virtual DAQ trace itself in SI as a Dataset (time_s [s], strain, stress_Pa [Pa]
and its parts). to_dict() is the summary.json of `shearrev simulate`, from the same code.)doc")
      .def_property_readonly(
          "samples", [](const SimData& d) { return samples_dict(d.output.result); },
          "Every output sample as a dict of arrays (reduced units).")
      .def_property_readonly(
          "flow_curve", [](const SimData& d) { return flow_curve_dict(d.output.result); },
          "The steady results (flowcurve.csv columns) as a dict of arrays.")
      .def_property_readonly(
          "reversal",
          [](const SimData& d) -> py::object {
            const auto it = d.output.summary.find("reversal");
            if (it == d.output.summary.end()) return py::none();
            return pyjson::from_json(*it);
          },
          "summary.json's reversal part (direct split, read-off), or None.")
      .def_property_readonly(
          "virtual_daq", [](const SimData& d) { return d.virtual_daq; },
          "The virtual DAQ trace in SI (virtual_daq.csv) as a Dataset.")
      .def_property_readonly(
          "warnings", [](const SimData& d) { return d.output.warnings; },
          "The simulator's warnings (and a failed read-off), one line each.")
      .def_property_readonly(
          "report_lines", [](const SimData& d) { return d.output.report_lines; },
          "The lines `shearrev simulate` prints: read-off against the direct split.")
      .def(
          "brief_report", [](const SimData& d) { return d.output.result.brief_report(); },
          "A few lines: steady results or reversal parts, steps, run time.")
      .def(
          "to_dict", [](const SimData& d) { return pyjson::from_json(d.output.summary); },
          "summary.json of `shearrev simulate` (schema shearrev.simulation.v1), from the same "
          "code.")
      .def(
          "to_pandas", [](const SimData& d) { return data_frame(samples_dict(d.output.result)); },
          "The samples as a pandas.DataFrame (needs pandas).");

  m.def("simulate", &run, py::arg("config"), py::kw_only(), py::arg("progress") = py::none(),
        py::arg("out") = py::none(),
        R"doc(
Runs the critical-load-model simulator (docs/physics.md section 6) with a config dict laid out as
the `shearrev simulate` TOML file (keys and defaults: data/sim/README.md): tables 'simulation',
'virtual_daq' (radius_m [m], eta0_Pa_s [Pa s], critical_load_N [N]) and 'restart'; other
top-level keys mean simulation.<key>, e.g. {'n_particles': 40, 'phi': 0.45, 'protocol':
'steady', 'shear_rate': 1.0, 'strain': 0.2}.

progress: called with a dict (fraction, strain_travelled, steps, eta_r, shear_rate) at every
output sample. out: also write the CLI's files into that directory. The GIL is released while
the simulator runs; Ctrl-C (checked at every output sample) stops the run cleanly and raises
KeyboardInterrupt, as does any exception raised by `progress`.)doc");
}

}  // namespace shearrev::python
