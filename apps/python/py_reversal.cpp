// shearrev.reversal / ReversalResult / synth_reversal: the read-off of lib/reversal, its record
// through lib/results (the very summary.json of `shearrev reversal`), and the synthetic traces.
#include <filesystem>
#include <memory>
#include <optional>
#include <pybind11_json/pybind11_json.hpp>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "apps/python/py_common.hpp"
#include "apps/python/py_types.hpp"
#include "calibration/solvent.hpp"
#include "core/sha256.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/reversal_run.hpp"
#include "results/synthetic_truth.hpp"
#include "reversal/analysis.hpp"
#include "reversal/synthetic.hpp"

namespace shearrev::python {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

/// A read-off and its summary.json, built once.
struct RunData {
  results::ReversalRun run;
  json summary;
};
using RunPtr = std::shared_ptr<RunData>;

struct RecordRef {
  RunPtr owner;
  std::size_t index = 0;
  [[nodiscard]] const reversal::ReversalRecord& get() const {
    return owner->run.result.reversals[index];
  }
};

struct CurveRef {
  RunPtr owner;
  std::size_t index = 0;
  [[nodiscard]] const reversal::ReversalCurve& get() const {
    return owner->run.result.curves[index];
  }
};

struct SyntheticData {
  DatasetPtr dataset;
  json truth;
};

// --- options from keyword arguments ---------------------------------------------------------
[[noreturn]] void bad_option(std::string_view name, const py::handle& value,
                             std::string_view expected) {
  raise_invalid(fmt::format("reversal option {} = {}; expected {}", name,
                            py::repr(value).cast<std::string>(), expected));
}
bool is_number(const py::handle& v) {
  return !py::isinstance<py::bool_>(v) &&
         (py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v));
}
void set_option(std::string_view name, const py::handle& v, double& out) {
  if (!is_number(v)) bad_option(name, v, "a number");
  out = v.cast<double>();
}
void set_option(std::string_view name, const py::handle& v, std::optional<double>& out) {
  if (v.is_none()) {
    out.reset();
    return;
  }
  if (!is_number(v)) bad_option(name, v, "a number or None");
  out = v.cast<double>();
}
void set_option(std::string_view name, const py::handle& v, bool& out) {
  if (!py::isinstance<py::bool_>(v)) bad_option(name, v, "True or False");
  out = v.cast<bool>();
}
void set_option(std::string_view name, const py::handle& v, int& out) {
  if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v)) {
    bad_option(name, v, "an integer");
  }
  out = v.cast<int>();
}
void set_option(std::string_view name, const py::handle& v, std::size_t& out) {
  if (!py::isinstance<py::int_>(v) || py::isinstance<py::bool_>(v) || v.cast<long long>() < 0) {
    bad_option(name, v, "a non-negative integer");
  }
  out = v.cast<std::size_t>();
}
void set_option(std::string_view name, const py::handle& v, reversal::RateNormalisation& out) {
  if (!py::isinstance<py::str>(v)) bad_option(name, v, "'measured' or 'nominal'");
  auto parsed = reversal::parse_rate_normalisation(v.cast<std::string>());
  if (!parsed) raise(parsed.error().with_context(fmt::format("reversal option {}", name)));
  out = *parsed;
}

void set_option(std::string_view name, const py::handle& v, reversal::AcrossReversalErrors& out) {
  if (!py::isinstance<py::str>(v)) bad_option(name, v, "'spread_or_pooled' or 'spread'");
  auto parsed = reversal::parse_across_reversal_errors(v.cast<std::string>());
  if (!parsed) raise(parsed.error().with_context(fmt::format("reversal option {}", name)));
  out = *parsed;
}

std::string option_names() {
  reversal::ReversalOptions probe;
  std::string names;
  reversal::ReversalOptions::visit(probe, [&names](std::string_view name, const auto&) {
    if (name.substr(0, 5) == "legs.") return;
    names += (names.empty() ? "" : ", ") + std::string(name);
  });
  return names + ", legs (a dict of legs.* options)";
}

/// Sets `name` (a ReversalOptions::visit name) from `value`; false when no option has it.
bool apply_option(reversal::ReversalOptions& o, const std::string& name, const py::handle& value) {
  bool found = false;
  reversal::ReversalOptions::visit(o, [&](std::string_view field_name, auto& field) {
    if (field_name != name) return;
    found = true;
    set_option(field_name, value, field);
  });
  return found;
}

reversal::ReversalOptions options_from_kwargs(const py::kwargs& kwargs) {
  reversal::ReversalOptions o;
  for (const auto& [key, value] : kwargs) {
    const std::string name = py::str(key).cast<std::string>();
    if (name == "legs") {
      if (!py::isinstance<py::dict>(value)) bad_option(name, value, "a dict of leg options");
      for (const auto& [k, v] : value.cast<py::dict>()) {
        const std::string leg = "legs." + py::str(k).cast<std::string>();
        if (!apply_option(o, leg, v)) {
          raise_invalid(fmt::format("reversal option {} unknown", leg));
        }
      }
      continue;
    }
    if (name.rfind("legs.", 0) == 0 || !apply_option(o, name, value)) {
      raise_invalid(
          fmt::format("reversal option '{}' unknown; expected one of: {}", name, option_names()));
    }
  }
  return o;
}

// --- the result ------------------------------------------------------------------------------
std::vector<std::string> record_warnings(const RecordRef& r) {
  // The read-off names a reversal's own warnings "reversal <index> at t = ...".
  const std::string prefix = fmt::format("reversal {} ", r.get().index);
  std::vector<std::string> out;
  for (const auto& w : r.owner->run.result.warnings) {
    if (w.rfind(prefix, 0) == 0) out.push_back(w);
  }
  return out;
}

py::object records_frame(const RunData& d) {
  py::list rows;
  for (const auto& rec : d.summary.at("reversals")) {
    json flat = rec;
    flat.erase("diagnostics");
    for (const auto& [k, v] : rec.at("diagnostics").items()) flat["diagnostics." + k] = v;
    rows.append(pyjson::from_json(flat));
  }
  return data_frame_from_records(rows);
}

template <typename T>
py::array_t<T> bin_column(const reversal::ReversalCurve& c, T reversal::CurveBin::*member) {
  py::array_t<T> a(static_cast<py::ssize_t>(c.bins.size()));
  T* out = a.mutable_data();
  for (std::size_t i = 0; i < c.bins.size(); ++i) out[i] = c.bins[i].*member;
  return a;
}

py::dict curve_columns(const reversal::ReversalCurve& c) {
  py::dict d;
  d["strain"] = bin_column(c, &reversal::CurveBin::strain);
  d["strain_low"] = bin_column(c, &reversal::CurveBin::strain_low);
  d["strain_high"] = bin_column(c, &reversal::CurveBin::strain_high);
  d["eta_rev"] = bin_column(c, &reversal::CurveBin::mean);
  d["eta_rev_stderr"] = bin_column(c, &reversal::CurveBin::standard_error);
  d["count"] = bin_column(c, &reversal::CurveBin::count);
  d["n_reversals"] = bin_column(c, &reversal::CurveBin::n_reversals);
  return d;
}

RunPtr run_reversal(const TracePtr& trace, std::optional<double> eta0,
                    std::optional<double> temperature_C, const py::kwargs& kwargs) {
  reversal::ReversalOptions options = options_from_kwargs(kwargs);
  if (kwargs.contains("eta0_Pa_s")) {
    if (eta0) raise_invalid("reversal: give eta0 or eta0_Pa_s, not both");
    eta0 = options.eta0_Pa_s;
  }
  if (eta0 && temperature_C) {
    raise_invalid("reversal: give eta0 or temperature_C, not both (as --eta0 / --temperature)");
  }
  if (eta0 && (!(*eta0 > 0.0) || !std::isfinite(*eta0))) {
    raise_invalid(fmt::format("eta0 {}; expected a solvent viscosity > 0 Pa s", *eta0));
  }
  const TraceData& t = *trace;
  auto data = std::make_shared<RunData>();
  results::ReversalRun& run = data->run;
  run.eta0 = unwrap(
      calibration::resolve_eta0(eta0, temperature_C, t.properties, t.profile->solvent, t.file));
  options.eta0_Pa_s = run.eta0.eta0_Pa_s;
  run.input_path = t.file;
  run.profile = results::ProfileRecord::of(*t.profile);
  run.calibration = results::CalibrationRecord::of(t.trace, t.block, t.profile->direct);
  run.options = options;
  Status status = without_gil([&]() -> Status {
    auto result = reversal::analyze_reversals(t.trace, options);
    if (!result) return t.file.empty() ? result.error() : result.error().with_context(t.file);
    run.result = std::move(*result);
    std::error_code ec;
    if (!t.file.empty() && fs::is_regular_file(t.file, ec)) {
      SHEARREV_ASSIGN_OR_RETURN(run.input_sha256, sha256_file(t.file));
    }
    data->summary = results::reversal_summary_json(run);
    return Status::ok();
  });
  check(status);
  return data;
}

}  // namespace

#define SHEARREV_RECORD(field, doc) \
  def_property_readonly(            \
      #field, [](const RecordRef& r) { return r.get().field; }, doc)
#define SHEARREV_DIAGNOSTIC(field, doc) \
  def_property_readonly(                \
      #field, [](const RecordRef& r) { return r.get().diagnostics.field; }, doc)

void bind_reversal(py::module_& m) {
  py::class_<RecordRef>(m, "ReversalRecord", R"doc(
One reversal of a read-off: eta_H, eta_inf, eta_C [-] (relative to eta0) with their total
standard errors (statistical (+) systematic) and both parts, the window start, the rates, and
its warnings. The same values as summary.json's reversals[].)doc")
      .SHEARREV_RECORD(index, "1 for the first reversal.")
      .SHEARREV_RECORD(used, "False for a short last leg left out of the summaries.")
      .SHEARREV_RECORD(rate_group, "Index into summary['by_rate'].")
      .SHEARREV_RECORD(time_s, "Reversal instant (line intersection) [s].")
      .SHEARREV_RECORD(shear_rate_1_per_s, "Signed nominal rate of the leg after it [1/s].")
      .SHEARREV_RECORD(fitted_rate_1_per_s, "Signed slope of that leg's strain fit [1/s].")
      .SHEARREV_RECORD(leg_strain, "Strain spanned by the leg after it [-].")
      .SHEARREV_RECORD(eta_H, "Hydrodynamic relative viscosity [-].")
      .SHEARREV_RECORD(eta_H_stderr, "Its total standard error [-].")
      .SHEARREV_RECORD(eta_H_stderr_statistical, "[-]")
      .SHEARREV_RECORD(eta_H_stderr_systematic, "[-]")
      .SHEARREV_RECORD(eta_inf, "Steady relative viscosity [-].")
      .SHEARREV_RECORD(eta_inf_stderr, "[-]")
      .SHEARREV_RECORD(eta_inf_stderr_statistical, "[-]")
      .SHEARREV_RECORD(eta_inf_stderr_systematic, "[-]")
      .SHEARREV_RECORD(eta_C, "Contact relative viscosity eta_inf - eta_H [-].")
      .SHEARREV_RECORD(eta_C_stderr, "[-]")
      .SHEARREV_RECORD(eta_C_stderr_statistical, "[-]")
      .SHEARREV_RECORD(eta_C_stderr_systematic, "[-]")
      .SHEARREV_RECORD(window_start_strain, "Where the hydrodynamic window starts [-].")
      .SHEARREV_RECORD(stress_before_Pa, "Mean steady stress before the reversal [Pa].")
      .SHEARREV_RECORD(stress_offset_Pa, "Stress offset subtracted from this cycle [Pa].")
      .SHEARREV_DIAGNOSTIC(eta_min, "Minimum of the binned eta_rev after the window start [-].")
      .SHEARREV_DIAGNOSTIC(eta_min_strain, "Strain since the reversal of that minimum [-].")
      .SHEARREV_DIAGNOSTIC(recovery_50_strain,
                           "Strain where eta_rev reaches eta_H + 0.5 eta_C [-] (NaN: never).")
      .SHEARREV_DIAGNOSTIC(recovery_90_strain,
                           "Strain where eta_rev reaches eta_H + 0.9 eta_C [-] (NaN: never).")
      .SHEARREV_DIAGNOSTIC(masked_samples, "Masked samples of the leg after the reversal.")
      .SHEARREV_DIAGNOSTIC(hydro_samples, "Samples averaged for eta_H.")
      .SHEARREV_DIAGNOSTIC(steady_samples, "Samples averaged for eta_inf.")
      .def_property_readonly(
          "diagnostics",
          [](const RecordRef& r) {
            return pyjson::from_json(
                r.owner->summary.at("reversals").at(r.index).at("diagnostics"));
          },
          "summary.json's diagnostics of this reversal (dict).")
      .def_property_readonly("warnings", &record_warnings,
                             "The read-off's warnings that name this reversal.")
      .def(
          "to_dict",
          [](const RecordRef& r) {
            return pyjson::from_json(r.owner->summary.at("reversals").at(r.index));
          },
          "This reversal as summary.json's reversals[] writes it.")
      .def("__repr__", [](const RecordRef& r) {
        const auto& x = r.get();
        return fmt::format(
            "<shearrev.ReversalRecord {}: eta_H {:.4g} +- {:.2g}, eta_inf {:.4g}, "
            "eta_C {:.4g}{}>",
            x.index, x.eta_H, x.eta_H_stderr, x.eta_inf, x.eta_C, x.used ? "" : " (not used)");
      });

  py::class_<CurveRef>(m, "ReversalCurve", R"doc(
eta_rev(gamma) after the reversals of one rate sign, averaged over reversals on a log-strain
grid: strain (bin centre) [-], strain_low / strain_high (edges) [-], eta_rev [-] and
eta_rev_stderr [-], count (samples), n_reversals. Columns of eta_rev.csv.)doc")
      .def_property_readonly(
          "rate_sign", [](const CurveRef& c) { return c.get().rate_sign; },
          "+1 or -1: the sign of the rate after the reversal.")
      .def_property_readonly(
          "strain",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::strain); },
          "Geometric bin centres [-].")
      .def_property_readonly(
          "strain_low",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::strain_low); },
          "Lower bin edges [-].")
      .def_property_readonly(
          "strain_high",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::strain_high); },
          "Upper bin edges [-].")
      .def_property_readonly(
          "eta_rev",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::mean); },
          "Mean over reversals of the per-reversal bin means [-].")
      .def_property_readonly(
          "eta_rev_stderr",
          [](const CurveRef& c) {
            return bin_column(c.get(), &reversal::CurveBin::standard_error);
          },
          "Their standard error [-].")
      .def_property_readonly(
          "count",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::count); },
          "Samples per bin, all reversals.")
      .def_property_readonly(
          "n_reversals",
          [](const CurveRef& c) { return bin_column(c.get(), &reversal::CurveBin::n_reversals); },
          "Reversals with a sample in the bin.")
      .def(
          "to_dict",
          [](const CurveRef& c) {
            py::dict d = curve_columns(c.get());
            py::dict out;
            out["rate_sign"] = c.get().rate_sign;
            for (const auto& [k, v] : d) out[k] = v.attr("tolist")();
            return out;
          },
          "The columns as lists (JSON-compatible).")
      .def(
          "to_pandas", [](const CurveRef& c) { return data_frame(curve_columns(c.get())); },
          "The columns as a pandas.DataFrame (needs pandas).")
      .def("__len__", [](const CurveRef& c) { return c.get().bins.size(); });

  py::class_<RunData, RunPtr>(m, "ReversalResult", R"doc(
The shear-reversal read-off of one trace: per-reversal records, eta_rev(gamma) curves, the
summary (one per rate in summary['by_rate']), warnings and diagnostics. to_dict() is the
summary.json that `shearrev reversal` writes, made by the same code.)doc")
      .def_property_readonly(
          "reversals",
          [](const RunPtr& d) {
            std::vector<RecordRef> out;
            for (std::size_t i = 0; i < d->run.result.reversals.size(); ++i) out.push_back({d, i});
            return out;
          },
          "Every reversal (used or not), as ReversalRecord.")
      .def_property_readonly(
          "curves",
          [](const RunPtr& d) {
            std::vector<CurveRef> out;
            for (std::size_t i = 0; i < d->run.result.curves.size(); ++i) out.push_back({d, i});
            return out;
          },
          "eta_rev(gamma) per rate sign (+1 first), as ReversalCurve.")
      .def_property_readonly(
          "summary", [](const RunPtr& d) { return pyjson::from_json(d->summary.at("summary")); },
          "summary.json's summary: shear_rate_1_per_s, n_reversals, eta_H, eta_inf, eta_C with "
          "_stderr, _stderr_statistical, _stderr_systematic, and by_rate (one per rate). "
          "Standard errors are None with one reversal.")
      .def_property_readonly(
          "warnings", [](const RunPtr& d) { return d->run.result.warnings; },
          "The trace's calibration warnings, then the read-off's; one line each.")
      .def_property_readonly(
          "eta0_Pa_s", [](const RunPtr& d) { return d->run.eta0.eta0_Pa_s; },
          "The solvent viscosity used [Pa s].")
      .def_property_readonly(
          "eta0_source", [](const RunPtr& d) { return d->run.eta0.source; },
          "Where eta0 came from (eta0=, a solvent model at a temperature, ...).")
      .def_property_readonly(
          "masked",
          [](const RunPtr& d) {
            return view(d->run.result.sample_masked, d, py::dtype::of<bool>());
          },
          "Boolean array per sample of the trace: True where the read-off masked it (motor "
          "transition, transducer lag); the `masked` channel of calibrated.h5.")
      .def_property_readonly(
          "diagnostics",
          [](const RunPtr& d) { return pyjson::from_json(d->summary.at("diagnostics")); },
          "summary.json's diagnostics of the whole trace (dict).")
      .def(
          "to_dict", [](const RunPtr& d) { return pyjson::from_json(d->summary); },
          "summary.json of `shearrev reversal` (schema shearrev.reversal.v1) as a dict: the same "
          "keys and numbers, from lib/results.")
      .def(
          "to_pandas", [](const RunPtr& d) { return records_frame(*d); },
          "One row per reversal (summary.json's reversals[], diagnostics as "
          "'diagnostics.<key>' columns) as a pandas.DataFrame (needs pandas).")
      .def(
          "eta_rev_csv", [](const RunPtr& d) { return results::reversal_curve_csv(d->run.result); },
          "The text of eta_rev.csv (strain,rate_sign,eta_rev,eta_rev_stderr,count,n_reversals).")
      .def(
          "brief_report", [](const RunPtr& d) { return d->run.result.brief_report(); },
          "A few lines: rate, eta_H, eta_inf, eta_C with errors, reversals, warnings.")
      .def("__repr__", [](const RunPtr& d) {
        return fmt::format("<shearrev.ReversalResult '{}': {} reversal(s)>", d->run.input_path,
                           d->run.result.reversals.size());
      });

  m.def("reversal", &run_reversal, py::arg("trace"), py::kw_only(), py::arg("eta0") = py::none(),
        py::arg("temperature_C") = py::none(),
        R"doc(
The shear-reversal read-off (Lin et al., PRL 115, 228304 (2015); docs/physics.md section 3) of a
CalibratedTrace: eta_rev(gamma) after every reversal, eta_H, eta_inf, eta_C with standard errors.

eta0: solvent viscosity [Pa s] (as --eta0); else temperature_C [degC] through the profile's
solvent model (as --temperature); else the trace's temperature_C metadata.
**options: any ReversalOptions field by its library name (the keys of summary.json's
provenance.options), e.g. hydro_window_min_strain=0.01, hydro_window_max_strain=0.2 [-],
steady_fraction=0.1, nominal_rate_1_per_s [1/s] (as --rate), rate_normalisation='measured' or
'nominal', lag_correction=False (as --no-lag-correction), legs={'hysteresis_fraction': ...}.
The GIL is released during the read-off. Errors raise shearrev.Error.)doc");

  py::class_<SyntheticData, std::shared_ptr<SyntheticData>>(m, "SyntheticTrace", R"doc(
A synthetic raw ARES-style trace (lib/reversal/synthetic.hpp): .dataset (the torque and strain
voltage channels [V], as read from a file) and .truth (the truth file of `shearrev synth
reversal` as a dict: the material eta_H, eta_C, eta_inf [-] and what an ideal read-off gives).)doc")
      .def_property_readonly(
          "dataset", [](const SyntheticData& s) { return s.dataset; },
          "The raw voltage channels [V] as a Dataset (calibrate it with the same profile).")
      .def_property_readonly(
          "truth", [](const SyntheticData& s) { return pyjson::from_json(s.truth); },
          "The truth file as a dict (material_window: what the default read-off estimates).")
      .def(
          "to_dict", [](const SyntheticData& s) { return pyjson::from_json(s.truth); },
          "The truth file of `shearrev synth reversal` (data_file empty).");

  m.def(
      "synth_reversal",
      [](const py::object& profile_or_path, const py::kwargs& kwargs) {
        const ProfilePtr profile = as_profile(profile_or_path);
        const json options_json = pyjson::to_json(kwargs);
        const auto options = unwrap(results::synthetic_options_from_json(options_json));
        auto trace = without_gil([&] { return reversal::synthesize_reversal(options, *profile); });
        auto out = std::make_shared<SyntheticData>();
        reversal::SyntheticTrace t = unwrap(std::move(trace));
        out->truth = results::synthetic_truth_json(t.truth, "");
        out->dataset = std::make_shared<Dataset>(std::move(t.dataset));
        return out;
      },
      py::arg("profile"),
      R"doc(
A synthetic shear-reversal trace with exact truth, for teaching and testing: the model
suspension eta_rev(gamma) = eta_H + eta_C (1 - exp(-max(0, gamma - gamma_d)/gamma_c)) played
through a model of the instrument given by `profile` (a voltage-form Profile, or its path).
**options: SyntheticReversalOptions fields by name (the truth file's options keys), e.g.
shear_rate_1_per_s=2.0 [1/s], legs=6, strain_amplitude=10 [-], sample_rate_hz=5000 [Hz],
eta0_Pa_s=0.98 [Pa s], eta_H=20, eta_C=30 [-], motor_response='linear'|'step'|'first_order',
motor_lag_s=0.005 [s], torque_noise_V, strain_noise_V [V], seed=1.)doc");
}

}  // namespace shearrev::python
