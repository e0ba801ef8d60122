// shearrev.FlowCurve / flow_curves / eta0_fit / master_curve / onset_fit: the flow-curve chain
// of lib/flow and lib/fit, called as `shearrev eta0`, `mastercurve` and `onset` call it.
//
// to_dict() of these results is lib/results' summary.json of those commands (results/eta0_fit,
// master_curve, onset_fit: the same writer, so the keys exist once), without the provenance the
// commands add (their inputs and options).
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <pybind11_json/pybind11_json.hpp>
#include <string>
#include <vector>

#include "apps/python/py_common.hpp"
#include "apps/python/py_types.hpp"
#include "fit/eta0_fit.hpp"
#include "fit/onset_stress.hpp"
#include "fit/wyart_cates_fit.hpp"
#include "flow/flow_curve.hpp"
#include "flow/flow_table.hpp"
#include "flow/master_curve.hpp"
#include "results/eta0_fit.hpp"
#include "results/flow_inputs.hpp"
#include "results/format.hpp"
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"

namespace shearrev::python {
using nlohmann::json;

namespace {

// --- flow curves ---------------------------------------------------------------------------
template <typename T>
py::array_t<T> point_column(const flow::FlowCurve& c, T flow::FlowPoint::*member) {
  py::array_t<T> a(static_cast<py::ssize_t>(c.points.size()));
  T* out = a.mutable_data();
  for (std::size_t i = 0; i < c.points.size(); ++i) out[i] = c.points[i].*member;
  return a;
}

py::dict flow_columns(const flow::FlowCurve& c) {
  py::dict d;
  d["stress_Pa"] = point_column(c, &flow::FlowPoint::stress_Pa);
  d["shear_rate_1_per_s"] = point_column(c, &flow::FlowPoint::shear_rate_1_per_s);
  d["viscosity_Pa_s"] = point_column(c, &flow::FlowPoint::viscosity_Pa_s);
  d["viscosity_stderr_Pa_s"] = point_column(c, &flow::FlowPoint::viscosity_stderr_Pa_s);
  d["temperature_C"] = point_column(c, &flow::FlowPoint::temperature_C);
  d["torque_N_m"] = point_column(c, &flow::FlowPoint::torque_N_m);
  d["flags"] = point_column(c, &flow::FlowPoint::flags);
  return d;
}

void warn_all(const std::vector<std::string>& warnings) {
  const py::object warn = py::module_::import("warnings").attr("warn");
  for (const auto& w : warnings) warn(w, py::module_::import("builtins").attr("UserWarning"), 2);
}

// --- eta0(T) ---------------------------------------------------------------------------------
struct Eta0Result {
  fit::Eta0Fit fit;
  std::vector<fit::PlateauViscosity> plateaus;
  /// Per plateau, as `shearrev eta0` writes them: the flag counts and the non-positive points
  /// (none for plateaus given as arrays: null in to_dict()).
  std::vector<flow::FlagSummary> flags;
  std::vector<std::vector<results::LeftOutPoints>> non_positive;
  std::vector<std::string> warnings;
  std::string plateau;  ///< the estimator asked for ("" when plateaus were given as arrays)

  [[nodiscard]] json to_json() const {
    results::Eta0Summary s{.fit = fit, .plateau = plateau, .warnings = warnings};
    for (std::size_t i = 0; i < plateaus.size(); ++i) {
      results::Eta0State& st = s.states.emplace_back(results::Eta0State{.plateau = plateaus[i]});
      if (i < flags.size()) st.flags = flags[i];
      if (i < non_positive.size()) st.non_positive = non_positive[i];
    }
    return results::eta0_summary_json(s);
  }
};

std::shared_ptr<Eta0Result> run_eta0_fit(
    const std::optional<std::vector<flow::FlowCurve>>& curves, const py::object& temperature_C,
    const py::object& eta0_Pa_s, const py::object& eta0_Pa_s_stderr, const std::string& model,
    const std::string& plateau, bool strict, std::optional<double> reference_temperature_C,
    std::optional<double> fixed_T0_K, std::optional<double> T0_prior_K, double T0_prior_sigma_K,
    double torque_resolution_N_m, double stress_per_torque_Pa_per_N_m) {
  const fit::Eta0FitOptions fit_options{.model = unwrap(fit::parse_eta0_model(model)),
                                        .reference_temperature_C = reference_temperature_C,
                                        .fixed_T0_K = fixed_T0_K,
                                        .T0_prior_K = T0_prior_K,
                                        .T0_prior_sigma_K = T0_prior_sigma_K};
  check(fit_options.validate());
  auto out = std::make_shared<Eta0Result>();
  if (curves.has_value() == !temperature_C.is_none()) {
    raise_invalid("eta0_fit: give flow curves, or temperature_C and eta0_Pa_s arrays");
  }
  if (curves) {
    out->plateau = plateau;
    const auto estimator = fit::parse_plateau_estimator(plateau);
    if (!estimator) raise(estimator.error().with_context("plateau"));
    const fit::PlateauOptions plateau_options{
        .estimator = *estimator,
        .torque_resolution_N_m = torque_resolution_N_m,
        .stress_per_torque_Pa_per_N_m = stress_per_torque_Pa_per_N_m};
    check(plateau_options.validate());
    const flow::FlagOptions flag_options{
        .torque_resolution_N_m = torque_resolution_N_m,
        .stress_per_torque_Pa_per_N_m = stress_per_torque_Pa_per_N_m};
    check(flag_options.validate());
    // The chain of `shearrev eta0` (cmd_eta0.cpp): merge within 0.5 K, flag, (--strict), plateau.
    const Status status = without_gil([&]() -> Status {
      for (const auto& c : flow::merge_same_temperature(*curves, 0.5)) {
        SHEARREV_ASSIGN_OR_RETURN(const flow::FlaggedCurve flagged,
                                  flow::flag_points(c, flag_options));
        if (strict) SHEARREV_RETURN_IF_ERROR(results::strict_check(flagged));
        for (const auto& w : flagged.summary.warnings) out->warnings.push_back(w);
        SHEARREV_ASSIGN_OR_RETURN(fit::PlateauViscosity p,
                                  fit::plateau_viscosity(flagged.curve, plateau_options));
        for (const auto& w : p.warnings) out->warnings.push_back(w);
        out->plateaus.push_back(std::move(p));
        out->flags.push_back(flagged.summary);
        out->non_positive.push_back(results::non_positive_points(flagged.curve));
      }
      return Status::ok();
    });
    check(status);
  } else {
    const auto t = to_vector(temperature_C, "temperature_C");
    const auto e = to_vector(eta0_Pa_s, "eta0_Pa_s");
    const auto se = to_vector(eta0_Pa_s_stderr, "eta0_Pa_s_stderr");
    if (e.size() != t.size() || (!se.empty() && se.size() != t.size())) {
      raise_invalid(
          fmt::format("eta0_fit: temperature_C has {} values, eta0_Pa_s {}, "
                      "eta0_Pa_s_stderr {}; expected equal lengths",
                      t.size(), e.size(), se.size()));
    }
    for (std::size_t i = 0; i < t.size(); ++i) {
      fit::PlateauViscosity p;
      p.label = fmt::format("{} C", t[i]);
      p.temperature_C = t[i];
      p.eta0_Pa_s = e[i];
      p.eta0_Pa_s_stderr = se.empty() ? 0.0 : se[i];
      p.n_points = 1;
      out->plateaus.push_back(std::move(p));
    }
  }
  auto fitted = without_gil([&] { return fit::fit_eta0(out->plateaus, fit_options); });
  out->fit = unwrap(std::move(fitted));
  for (const auto& w : out->fit.warnings) out->warnings.push_back(w);
  return out;
}

// --- master curves ---------------------------------------------------------------------------
flow::ShiftState shift_state(const py::handle& s, std::size_t k) {
  flow::ShiftState state;
  if (py::isinstance<flow::FlowCurve>(s)) {
    const auto& c = s.cast<const flow::FlowCurve&>();
    state.label = c.label;
    auto t = c.resolved_temperature_C();
    state.temperature_C = t ? *t : flow::kNaN;
    for (const auto& p : c.points) {
      if (!p.usable()) continue;
      state.x.push_back(p.stress_Pa);
      state.y.push_back(p.viscosity_Pa_s);
      state.y_relative_stderr.push_back(p.viscosity_stderr_Pa_s / p.viscosity_Pa_s);
    }
    return state;
  }
  if (!py::isinstance<py::dict>(s)) {
    raise_invalid(
        fmt::format("master_curve: state {} is a {}; expected a FlowCurve or a dict "
                    "with x, y, temperature_C",
                    k, py::str(s.get_type().attr("__name__")).cast<std::string>()));
  }
  const py::dict d = s.cast<py::dict>();
  for (const auto& item : d) {
    const std::string name = py::str(item.first).cast<std::string>();
    if (name != "x" && name != "y" && name != "y2" && name != "temperature_C" && name != "label" &&
        name != "y_relative_stderr" && name != "y2_relative_stderr") {
      raise_invalid(
          fmt::format("master_curve: state {} has key '{}'; expected x, y, y2, "
                      "temperature_C, label, y_relative_stderr, y2_relative_stderr",
                      k, name));
    }
  }
  if (!d.contains("x") || !d.contains("y")) {
    raise_invalid(fmt::format("master_curve: state {} needs 'x' and 'y'", k));
  }
  state.x = to_vector(d["x"], "x");
  state.y = to_vector(d["y"], "y");
  if (d.contains("y2")) state.y2 = to_vector(d["y2"], "y2");
  if (d.contains("y_relative_stderr")) {
    state.y_relative_stderr = to_vector(d["y_relative_stderr"], "y_relative_stderr");
  }
  if (d.contains("y2_relative_stderr")) {
    state.y2_relative_stderr = to_vector(d["y2_relative_stderr"], "y2_relative_stderr");
  }
  state.temperature_C =
      d.contains("temperature_C") ? d["temperature_C"].cast<double>() : flow::kNaN;
  state.label =
      d.contains("label") ? py::str(d["label"]).cast<std::string>() : fmt::format("state {}", k);
  return state;
}

json master_json(const flow::MasterCurveResult& r) {
  return results::master_curve_summary_json(
      results::MasterCurveSummary::of(r, r.reference_temperature_C));
}

// --- onset -------------------------------------------------------------------------------------
struct OnsetResult {
  flow::RelativeViscosityCurve curve;
  std::optional<double> phi;
  fit::WyartCatesFit wc;
  fit::OnsetStress onset;
  double slope_threshold = 0.1;

  std::string eta0_source;  ///< "eta0_Pa_s X Pa s", or "eta_r given"
  std::vector<results::LeftOutPoints> non_positive;

  /// A state of `shearrev onset`'s summary.json.
  [[nodiscard]] json to_json() const {
    results::OnsetState s{.eta0_source = eta0_source,
                          .non_positive = non_positive,
                          .wyart_cates = wc,
                          .volume_fraction = phi,
                          .onset_method = results::onset_method_text(slope_threshold),
                          .onset = onset};
    s.set_curve(curve);
    return results::onset_state_json(s);
  }
};

}  // namespace

void bind_flow(py::module_& m) {
  py::class_<flow::FlowCurve>(m, "FlowCurve", R"doc(
A steady flow curve: per point stress_Pa [Pa], shear_rate_1_per_s [1/s], viscosity_Pa_s
[Pa s] (and its stderr), temperature_C [degC], torque_N_m [N m] and flags (FlowPointFlag bits:
0 = usable; the fits flag points themselves). Built from arrays, or by flow_curves(dataset).)doc")
      .def(py::init([](const py::object& stress_Pa, const py::object& shear_rate_1_per_s,
                       const py::object& viscosity_Pa_s, const py::object& torque_N_m,
                       double temperature_C, const std::string& label) {
             const auto s = to_vector(stress_Pa, "stress_Pa");
             const auto r = to_vector(shear_rate_1_per_s, "shear_rate_1_per_s");
             const auto v = to_vector(viscosity_Pa_s, "viscosity_Pa_s");
             const auto t = to_vector(torque_N_m, "torque_N_m");
             return unwrap(flow::make_flow_curve(label, temperature_C, s, r, v, t));
           }),
           py::arg("stress_Pa"), py::arg("shear_rate_1_per_s"),
           py::arg("viscosity_Pa_s") = py::none(), py::arg("torque_N_m") = py::none(),
           py::arg("temperature_C") = flow::kNaN, py::arg("label") = "",
           "viscosity_Pa_s defaults to stress / rate; temperature_C [degC] is the state's.")
      .def_readonly("label", &flow::FlowCurve::label, "State name (file, block, ...).")
      .def_readonly("temperature_C", &flow::FlowCurve::temperature_C,
                    "State temperature [degC] (NaN when unknown).")
      .def_property_readonly(
          "stress_Pa",
          [](const flow::FlowCurve& c) { return point_column(c, &flow::FlowPoint::stress_Pa); },
          "Shear stress per point [Pa].")
      .def_property_readonly(
          "shear_rate_1_per_s",
          [](const flow::FlowCurve& c) {
            return point_column(c, &flow::FlowPoint::shear_rate_1_per_s);
          },
          "Shear rate per point [1/s].")
      .def_property_readonly(
          "viscosity_Pa_s",
          [](const flow::FlowCurve& c) {
            return point_column(c, &flow::FlowPoint::viscosity_Pa_s);
          },
          "Viscosity per point [Pa s].")
      .def_property_readonly(
          "flags",
          [](const flow::FlowCurve& c) { return point_column(c, &flow::FlowPoint::flags); },
          "FlowPointFlag bits per point (0 = usable).")
      .def(
          "to_pandas", [](const flow::FlowCurve& c) { return data_frame(flow_columns(c)); },
          "Every point (stress_Pa, shear_rate_1_per_s, viscosity_Pa_s, ..., flags) as a "
          "pandas.DataFrame (needs pandas).")
      .def("__len__", [](const flow::FlowCurve& c) { return c.points.size(); })
      .def("__repr__", [](const flow::FlowCurve& c) {
        return fmt::format("<shearrev.FlowCurve '{}' at {} C, {} points>", c.label, c.temperature_C,
                           c.points.size());
      });

  m.def(
      "flow_curves",
      [](const DatasetPtr& dataset, const std::string& stress, const std::string& shear_rate,
         const std::string& viscosity, const std::string& torque, const std::string& temperature,
         bool require_temperature, const std::optional<std::vector<double>>& temperatures,
         const std::optional<std::map<std::string, double>>& block_temperatures) {
        const flow::FlowChannelNames names{.stress = stress,
                                           .shear_rate = shear_rate,
                                           .viscosity = viscosity,
                                           .torque = torque,
                                           .temperature = temperature,
                                           .require_temperature = require_temperature};
        results::BlockTemperatures given;
        if (temperatures) given.in_block_order = *temperatures;
        if (block_temperatures) {
          for (const auto& [name, t] : *block_temperatures) {
            given.by_name.push_back(fmt::format("{}={}", name, t));
          }
        }
        auto table = without_gil([&]() -> Expected<flow::FlowTable> {
          if (given.empty()) return flow::flow_curves_from_dataset(*dataset, names);
          // The temperatures go into the blocks' properties, as --temperatures does: on a copy,
          // so the caller's Dataset is left as read (a flow-curve file is small).
          Dataset copy = *dataset;
          std::vector<Dataset*> datasets{&copy};
          SHEARREV_RETURN_IF_ERROR(results::assign_block_temperatures(datasets, given));
          return flow::flow_curves_from_dataset(copy, names);
        });
        flow::FlowTable t = unwrap(std::move(table));
        warn_all(t.warnings);
        // Labels name the file too, as the flow commands' summaries do (results/flow_inputs.cpp).
        for (auto& c : t.curves) {
          if (!dataset->path.empty() && c.label != dataset->path) {
            c.label = fmt::format("{}: {}", dataset->path, c.label);
          }
        }
        return t.curves;
      },
      py::arg("dataset"), py::kw_only(), py::arg("stress") = "", py::arg("shear_rate") = "",
      py::arg("viscosity") = "", py::arg("torque") = "", py::arg("temperature") = "",
      py::arg("require_temperature") = true, py::arg("temperatures") = py::none(),
      py::arg("block_temperatures") = py::none(),
      R"doc(
One FlowCurve per block of a Dataset (channels found by name unless given, units to SI, the
temperature from a channel, the metadata or the block name; labels 'file: block' as the flow
commands write them). temperatures: one [degC] per block in order, block_temperatures:
{block name: [degC]} (as --temperatures / --block-temperature), for blocks that carry none or
a wrong one. The library's warnings are issued as Python warnings.)doc");

  py::class_<Eta0Result, std::shared_ptr<Eta0Result>>(m, "Eta0Fit", R"doc(
A fitted solvent viscosity eta0(T): parameters with standard errors and units, T_ref,
residuals, covariance, plateaus per temperature, solver summary, warnings. to_dict() uses the
keys of `shearrev eta0`'s summary.json.)doc")
      .def_property_readonly(
          "model", [](const Eta0Result& r) { return fit::eta0_model_name(r.fit.model); },
          "'arrhenius', 'vft', 'wlf' or 'cheng'.")
      .def_property_readonly(
          "parameters",
          [](const Eta0Result& r) { return pyjson::from_json(r.to_json().at("parameters")); },
          "{name: {value, stderr, unit, fixed}}.")
      .def_property_readonly(
          "reference_temperature_C",
          [](const Eta0Result& r) { return r.fit.reference_temperature_C; },
          "T_ref used (Arrhenius, WLF) [degC].")
      .def_property_readonly(
          "rms_ln_residual", [](const Eta0Result& r) { return r.fit.rms_ln_residual; },
          "sqrt(mean (ln eta0 - model)^2) [-].")
      .def_property_readonly(
          "warnings", [](const Eta0Result& r) { return r.warnings; },
          "Flagging, plateau and fit warnings, one line each.")
      .def(
          "eta0_at", [](const Eta0Result& r, double t) { return unwrap(r.fit.eta0_at(t)); },
          py::arg("temperature_C"), "eta0 [Pa s] of the fitted model at temperature_C [degC].")
      .def(
          "eta0_relative_stderr_at",
          [](const Eta0Result& r, double t) { return unwrap(r.fit.eta0_relative_stderr_at(t)); },
          py::arg("temperature_C"), "Standard error of ln eta0 at temperature_C (delta method).")
      .def(
          "brief_report", [](const Eta0Result& r) { return r.fit.brief_report(); },
          "A few lines: model, parameters with standard errors, residual.")
      .def(
          "to_dict", [](const Eta0Result& r) { return pyjson::from_json(r.to_json()); },
          "JSON-compatible, the keys of `shearrev eta0`'s summary.json (without provenance).")
      .def(
          "to_pandas",
          [](const Eta0Result& r) {
            py::list rows;
            for (const auto& s : r.to_json().at("states")) rows.append(pyjson::from_json(s));
            return data_frame_from_records(rows);
          },
          "One row per plateau (to_dict()['states']) as a pandas.DataFrame (needs pandas).");

  m.def("eta0_fit", &run_eta0_fit, py::arg("curves") = py::none(), py::kw_only(),
        py::arg("temperature_C") = py::none(), py::arg("eta0_Pa_s") = py::none(),
        py::arg("eta0_Pa_s_stderr") = py::none(), py::arg("model") = "arrhenius",
        py::arg("plateau") = "auto", py::arg("strict") = false,
        py::arg("reference_temperature_C") = py::none(), py::arg("fixed_T0_K") = py::none(),
        py::arg("T0_prior_K") = py::none(), py::arg("T0_prior_sigma_K") = 10.0,
        py::arg("torque_resolution_N_m") = 1e-7, py::arg("stress_per_torque_Pa_per_N_m") = 0.0,
        R"doc(
Fits eta0(T) (model 'arrhenius', 'vft', 'wlf' or 'cheng') as `shearrev eta0` does: from
Newtonian FlowCurves (states within 0.5 K merged; points below torque_resolution_N_m [N m]
flagged, as are non-positive and non-finite points, which strict=True makes an error; one
plateau per state by `plateau` = 'auto' (the Newtonian plateau chosen from the data, then
stress = eta0 rate + offset over it; stress_per_torque_Pa_per_N_m [Pa/(N m)] sets the torque
floor for points without a torque) | 'offset' (that fit over every usable point) | 'median' |
'mean'), or directly from arrays temperature_C [degC], eta0_Pa_s [Pa s] (and eta0_Pa_s_stderr
[Pa s]).
reference_temperature_C [degC] (Arrhenius, WLF), fixed_T0_K / T0_prior_K, T0_prior_sigma_K [K]
(VFT, WLF). The GIL is released during the fit.)doc");

  py::class_<flow::MasterCurveResult>(m, "MasterCurve", R"doc(
Shift factors log10_aT (x_reduced = aT x) and log10_bT (y_reduced = y / bT) per state with
standard errors, the collapse metric S before and after, and WLF and Arrhenius fits of log10
aT. to_dict() uses the keys of `shearrev mastercurve`'s summary.json.)doc")
      .def_property_readonly(
          "log10_aT",
          [](const flow::MasterCurveResult& r) {
            std::vector<double> v;
            for (const auto& s : r.shifts) v.push_back(s.log10_aT);
            return copy_array(v);
          },
          "Horizontal shift per state, input order (x_reduced = aT x) [decades].")
      .def_property_readonly(
          "log10_aT_stderr",
          [](const flow::MasterCurveResult& r) {
            std::vector<double> v;
            for (const auto& s : r.shifts) v.push_back(s.log10_aT_stderr);
            return copy_array(v);
          },
          "Its standard error [decades] (0 at the reference).")
      .def_property_readonly(
          "log10_bT",
          [](const flow::MasterCurveResult& r) {
            std::vector<double> v;
            for (const auto& s : r.shifts) v.push_back(s.log10_bT);
            return copy_array(v);
          },
          "Vertical shift per state (y_reduced = y / bT) [decades].")
      .def_property_readonly(
          "log10_bT_stderr",
          [](const flow::MasterCurveResult& r) {
            std::vector<double> v;
            for (const auto& s : r.shifts) v.push_back(s.log10_bT_stderr);
            return copy_array(v);
          },
          "Its standard error [decades].")
      .def_property_readonly(
          "wlf",
          [](const flow::MasterCurveResult& r) {
            return pyjson::from_json(master_json(r).at("wlf"));
          },
          "WLF fit of log10 aT: C1, C2_K [K] with stderrs, T_ref_C [degC], rms_residual, note.")
      .def_property_readonly(
          "arrhenius",
          [](const flow::MasterCurveResult& r) {
            return pyjson::from_json(master_json(r).at("arrhenius"));
          },
          "Arrhenius fit of log10 aT: Ea_over_R_K [K] with stderr, T_ref_C, rms_residual, note.")
      .def_readonly("warnings", &flow::MasterCurveResult::warnings, "One line each.")
      .def("brief_report", &flow::MasterCurveResult::brief_report,
           "A few lines: shifts, collapse before and after, WLF and Arrhenius.")
      .def(
          "to_dict",
          [](const flow::MasterCurveResult& r) { return pyjson::from_json(master_json(r)); },
          "JSON-compatible, the keys of `shearrev mastercurve`'s summary.json that the fit "
          "holds (without provenance and options).")
      .def(
          "to_pandas",
          [](const flow::MasterCurveResult& r) {
            py::list rows;
            for (const auto& s : master_json(r).at("states")) rows.append(pyjson::from_json(s));
            return data_frame_from_records(rows);
          },
          "One row per state (label, temperature_C, shifts, stderrs) as a pandas.DataFrame.");

  m.def(
      "master_curve",
      [](const py::sequence& states, std::optional<double> reference_temperature_C, bool horizontal,
         bool vertical, std::size_t reference_state, double max_abs_log10_shift,
         std::size_t min_overlap_points, double log10_uncertainty, double knots_per_decade,
         double smoothing, int max_iterations) {
        std::vector<flow::ShiftState> s;
        for (std::size_t k = 0; k < states.size(); ++k) s.push_back(shift_state(states[k], k));
        const flow::MasterCurveOptions options{.horizontal = horizontal,
                                               .vertical = vertical,
                                               .reference_temperature_C = reference_temperature_C,
                                               .reference_state = reference_state,
                                               .max_abs_log10_shift = max_abs_log10_shift,
                                               .min_overlap_points = min_overlap_points,
                                               .log10_uncertainty = log10_uncertainty,
                                               .knots_per_decade = knots_per_decade,
                                               .smoothing = smoothing,
                                               .max_iterations = max_iterations};
        check(options.validate());
        auto r = without_gil([&] { return flow::build_master_curve(s, options); });
        return unwrap(std::move(r));
      },
      py::arg("states"), py::kw_only(), py::arg("reference_temperature_C") = py::none(),
      py::arg("horizontal") = true, py::arg("vertical") = false, py::arg("reference_state") = 0,
      py::arg("max_abs_log10_shift") = 8.0, py::arg("min_overlap_points") = 3,
      py::arg("log10_uncertainty") = 0.0, py::arg("knots_per_decade") = 4.0,
      py::arg("smoothing") = 1e-3, py::arg("max_iterations") = 100,
      R"doc(
Free-shifting master curve (lib/flow/master_curve.hpp) of `states`: dicts {'x', 'y' (> 0, any
unit), 'temperature_C' [degC], optional 'label', 'y2', 'y_relative_stderr'}, or FlowCurves
(x = stress [Pa], y = viscosity [Pa s], usable points). reference_temperature_C [degC] (else
reference_state), horizontal (log10 aT) and/or vertical (log10 bT) shifts. The GIL is released
during the fit.)doc");

  py::class_<OnsetResult, std::shared_ptr<OnsetResult>>(m, "OnsetFit", R"doc(
A Wyart-Cates fit of eta_r(sigma) (sigma* [Pa], phi_0 and phi_m or the ratios phi/phi_0 and
phi/phi_m, with standard errors, every start and the Ceres summary) and the onset stress [Pa]
read from the data. to_dict() uses the keys of a state of `shearrev onset`'s summary.json.)doc")
      .def_property_readonly(
          "sigma_star_Pa", [](const OnsetResult& r) { return r.wc.params.sigma_star_Pa; },
          "The fitted onset stress scale sigma* [Pa].")
      .def_property_readonly(
          "parameters",
          [](const OnsetResult& r) {
            return pyjson::from_json(r.to_json().at("wyart_cates").at("parameters"));
          },
          "{name: {value, stderr, unit, fixed}}.")
      .def_property_readonly(
          "onset_found", [](const OnsetResult& r) { return r.onset.found; },
          "True when the slope crosses slope_threshold inside the data.")
      .def_property_readonly(
          "onset_stress_Pa",
          [](const OnsetResult& r) -> py::object {
            if (!r.onset.found) return py::none();
            return py::float_(r.onset.onset_stress_Pa);
          },
          "The onset read from the data [Pa] (None when not found).")
      .def_property_readonly(
          "onset_stress_Pa_stderr",
          [](const OnsetResult& r) -> py::object {
            if (!r.onset.found) return py::none();
            return py::float_(r.onset.onset_stress_Pa_stderr);
          },
          "Its bootstrap standard error [Pa] (None when not found).")
      .def_property_readonly(
          "warnings", [](const OnsetResult& r) { return r.wc.warnings; },
          "The Wyart-Cates fit's warnings, one line each.")
      .def(
          "brief_report", [](const OnsetResult& r) { return r.wc.brief_report(); },
          "A few lines: the Wyart-Cates parameters with standard errors and the solver.")
      .def(
          "to_dict", [](const OnsetResult& r) { return pyjson::from_json(r.to_json()); },
          "JSON-compatible, the keys of a state of `shearrev onset`'s summary.json.")
      .def(
          "to_pandas",
          [](const OnsetResult& r) {
            py::dict columns;
            columns["stress_Pa"] = copy_array(r.curve.stress_Pa);
            columns["eta_r"] = copy_array(r.curve.relative_viscosity);
            columns["eta_r_stderr"] = copy_array(r.curve.relative_viscosity_stderr);
            columns["flags"] = copy_array(r.curve.flags);
            return data_frame(columns);
          },
          "The fitted points: stress_Pa [Pa], eta_r [-], eta_r_stderr [-], flags (0 = fitted) "
          "as a pandas.DataFrame.");

  m.def(
      "onset_fit",
      [](const std::optional<flow::FlowCurve>& curve, const py::object& stress_Pa,
         const py::object& eta_r, const py::object& eta_r_stderr, std::optional<double> eta0_Pa_s,
         std::optional<double> phi, const std::string& form, double beta, bool fit_beta,
         bool fit_amplitude, std::size_t n_starts, double slope_threshold, std::size_t half_width,
         std::size_t n_bootstrap, std::uint64_t seed, double torque_resolution_N_m,
         double temperature_C, const std::string& label) {
        auto out = std::make_shared<OnsetResult>();
        out->phi = phi;
        out->slope_threshold = slope_threshold;
        const auto parsed_form = flow::parse_friction_fraction(form);
        if (!parsed_form) raise(parsed_form.error().with_context("form"));
        const fit::WyartCatesFitOptions wc_options{.form = *parsed_form,
                                                   .beta = beta,
                                                   .fit_beta = fit_beta,
                                                   .fit_amplitude = fit_amplitude,
                                                   .n_starts = n_starts};
        check(wc_options.validate());
        const fit::OnsetStressOptions onset_options{.slope_threshold = slope_threshold,
                                                    .half_width = half_width,
                                                    .n_bootstrap = n_bootstrap,
                                                    .seed = seed};
        check(onset_options.validate());
        if (phi && !(std::isfinite(*phi) && *phi > 0.0 && *phi < 1.0)) {
          raise_invalid(fmt::format("phi {}: a volume fraction must be in (0, 1)", *phi));
        }
        if (curve.has_value() == !stress_Pa.is_none()) {
          raise_invalid("onset_fit: give a FlowCurve (with eta0_Pa_s), or stress_Pa and eta_r");
        }
        if (curve) {
          if (!eta0_Pa_s) raise_invalid("onset_fit: a FlowCurve needs eta0_Pa_s [Pa s]");
          const flow::FlagOptions flag_options{.torque_resolution_N_m = torque_resolution_N_m};
          check(flag_options.validate());
          const auto flagged = unwrap(flow::flag_points(*curve, flag_options));
          out->curve = unwrap(flow::relative_viscosity(flagged.curve, *eta0_Pa_s));
          out->eta0_source = fmt::format("eta0_Pa_s {} Pa s", *eta0_Pa_s);
          out->non_positive = results::non_positive_points(flagged.curve);
        } else {
          const auto s = to_vector(stress_Pa, "stress_Pa");
          const auto e = to_vector(eta_r, "eta_r");
          const auto se = to_vector(eta_r_stderr, "eta_r_stderr");
          out->curve = unwrap(flow::make_relative_viscosity_curve(label, temperature_C, s, e, se));
          out->eta0_source = "eta_r given";
        }
        const Status status = without_gil([&]() -> Status {
          const std::vector<fit::WcCurve> wc = {{out->curve, phi}};
          SHEARREV_ASSIGN_OR_RETURN(out->wc, fit::fit_wyart_cates(wc, wc_options));
          SHEARREV_ASSIGN_OR_RETURN(out->onset, fit::onset_stress(out->curve, onset_options));
          return Status::ok();
        });
        check(status);
        return out;
      },
      py::arg("curve") = py::none(), py::kw_only(), py::arg("stress_Pa") = py::none(),
      py::arg("eta_r") = py::none(), py::arg("eta_r_stderr") = py::none(),
      py::arg("eta0_Pa_s") = py::none(), py::arg("phi") = py::none(),
      py::arg("form") = "exponential", py::arg("beta") = 1.0, py::arg("fit_beta") = false,
      py::arg("fit_amplitude") = false, py::arg("n_starts") = 5, py::arg("slope_threshold") = 0.1,
      py::arg("half_width") = 2, py::arg("n_bootstrap") = 200, py::arg("seed") = 1,
      py::arg("torque_resolution_N_m") = 1e-7, py::arg("temperature_C") = flow::kNaN,
      py::arg("label") = "",
      R"doc(
Onset-stress fit of one state, as `shearrev onset` does per state: a Wyart-Cates fit of
eta_r(sigma) (form 'exponential' | 'stretched'; with phi the jamming fractions phi_0, phi_m are
fitted, else the ratios) and the onset read from the data (where d ln eta_r / d ln sigma first
exceeds slope_threshold; bootstrap stderr with n_bootstrap replicas, seeded). Input: a FlowCurve
with eta0_Pa_s [Pa s] (eta_r = eta / eta0; points below torque_resolution_N_m flagged), or
arrays stress_Pa [Pa], eta_r [-] (and eta_r_stderr [-]). The GIL is released during the fit.)doc");
}

}  // namespace shearrev::python
