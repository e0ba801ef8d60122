#include "results/master_curve.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "results/flow_tables.hpp"
#include "results/format.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {
namespace {

using detail::read_object;
using detail::write_object;
using nlohmann::json;

constexpr const char* kConvention =
    "x_reduced = aT * x, y_reduced = y / bT; log10; aT = bT = 1 at T_ref";
constexpr const char* kMetric = "Houdayer-Hartmann reduced chi^2 S (~1: collapse within noise)";
constexpr const char* kEta0PropagatedInto =
    "master_curve.csv eta_r_stderr, in quadrature with the point's own stderr (the eta0 part "
    "alone where that is unknown); not into the shift fit";

template <class S, class F>
void shift_keys(S& s, F&& f) {
  f("label", s.label), f("temperature_C", s.temperature_C), f("log10_aT", s.log10_aT);
  f("log10_aT_stderr", s.log10_aT_stderr), f("log10_bT", s.log10_bT);
  f("log10_bT_stderr", s.log10_bT_stderr), f("n_points", s.n_points);
}

// The laws' values are null when the law is not valid; T_ref_C and note always.
template <class W, class F>
void wlf_values(W& w, F&& f) {
  f("C1", w.C1), f("C1_stderr", w.C1_stderr), f("C2_K", w.C2_K), f("C2_K_stderr", w.C2_K_stderr);
  f("rms_residual", w.rms_residual);
}
template <class A, class F>
void arrhenius_values(A& a, F&& f) {
  f("Ea_over_R_K", a.Ea_over_R_K), f("Ea_over_R_K_stderr", a.Ea_over_R_K_stderr);
  f("rms_residual", a.rms_residual);
}
template <class L, class F>
void law_keys(L& l, F&& f) {
  f("T_ref_C", l.T_ref_C), f("note", l.note);
}

template <class Q, class F>
void quality_keys(Q& q, F&& f) {
  f("n_points_compared", q.n_points_compared), f("n_curves_compared", q.n_curves_compared);
  f("note", q.note);
}

template <class E, class F>
void eta0_keys(E& e, F&& f) {
  f("eta0_Pa_s", e.eta0_Pa_s), f("relative_stderr", e.relative_stderr), f("method", e.method);
}

template <class T, class F>
void fit_keys(T& t, F&& f) {
  f("reduced_chi2", t.reduced_chi2), f("iterations", t.iterations), f("converged", t.converged);
  f("log10_noise", t.log10_noise);
}

template <class S, class F>
void summary_keys(S& s, F&& f) {
  f("tref_C", s.tref_C), f("warnings", s.warnings);
}

template <class L, class Values>
json law_json(const L& law, Values values) {
  json j = write_object(law, values);
  if (!law.valid) {
    for (auto it = j.begin(); it != j.end(); ++it) *it = nullptr;
  }
  json rest = write_object(law, [](auto& x, auto&& f) { law_keys(x, f); });
  j.update(rest);
  return j;
}

// `first`: the law's first value, a number exactly when the law was valid.
template <class L, class Values>
Status read_law(const json& root, const char* key, const char* first, const std::string& file,
                L& law, Values values) {
  const auto it = root.find(key);
  if (it == root.end()) return Status::ok();
  const std::string where = file + ": " + key;
  SHEARREV_RETURN_IF_ERROR(read_object(*it, where, law, values));
  SHEARREV_RETURN_IF_ERROR(read_object(*it, where, law, [](auto& x, auto&& f) { law_keys(x, f); }));
  law.valid = it->is_object() && it->contains(first) && (*it)[first].is_number();
  return Status::ok();
}

json quality_json(const flow::CollapseQuality& q) {
  json j = write_object(q, [](auto& x, auto&& f) { quality_keys(x, f); });
  j["S"] = q.S ? json_number(*q.S) : json(nullptr);
  return j;
}

Status read_quality(const json& j, const std::string& where, flow::CollapseQuality& q) {
  double S = std::numeric_limits<double>::quiet_NaN();
  SHEARREV_RETURN_IF_ERROR(read_object(j, where, q, [&S](auto& x, auto&& f) {
    quality_keys(x, f);
    f("S", S);
  }));
  if (std::isfinite(S)) q.S = S;
  return Status::ok();
}

Status read_qualities(const json& collapse, const char* key, const std::string& file,
                      std::vector<flow::CollapseQuality>& out) {
  return detail::read_array(collapse, key, file + ": collapse.",
                            [&](const json& e, const std::string& at) -> Status {
                              SHEARREV_RETURN_IF_ERROR(read_quality(e, at, out.emplace_back()));
                              return Status::ok();
                            });
}

}  // namespace

MasterCurveSummary MasterCurveSummary::of(const flow::MasterCurveResult& r, double tref_C) {
  MasterCurveSummary s;
  s.tref_C = tref_C;
  s.wlf = r.wlf;
  s.arrhenius = r.arrhenius;
  s.quality_before = r.quality_before;
  s.quality_after = r.quality_after;
  s.anchor_state = r.anchor_state;
  if (r.anchor_state < r.shifts.size()) {
    const flow::StateShift& anchor = r.shifts[r.anchor_state];
    s.reference_method =
        anchor.temperature_C == tref_C
            ? fmt::format("T_ref {} C is the measured state '{}'", tref_C, anchor.label)
            : fmt::format(
                  "T_ref {} C is not a measured state (it lies between states, or the nearest "
                  "state's mean temperature differs): fit anchored at the nearest state '{}' "
                  "({:.4g} C), its shift at T_ref from a weighted line of log10 aT vs 1/T "
                  "(log10 bT vs T) through all states, subtracted from every shift",
                  tref_C, anchor.label, anchor.temperature_C);
  }
  for (const auto& shift : r.shifts) s.states.push_back(MasterCurveState{.shift = shift});
  s.fit = ShiftFitStats{.reduced_chi2 = r.reduced_chi2,
                        .iterations = r.iterations,
                        .converged = r.converged,
                        .log10_noise = r.log10_noise};
  s.warnings = r.warnings;
  return s;
}

json master_curve_summary_json(const MasterCurveSummary& s) {
  json j = write_object(s, [](auto& x, auto&& f) { summary_keys(x, f); });
  j["schema"] = kMasterCurveSchema;
  j["mode"] = s.physics ? "physics" : "free";
  j["convention"] = kConvention;
  const json y2 = s.y2.empty() ? json(nullptr) : json(s.y2);
  j["channels"] = s.physics ? json{{"x", "stress [Pa]"}, {"y", "eta_r = eta / eta0(T) [-]"}}
                            : json{{"x", s.x}, {"y", s.y}, {"y2", y2}};
  j["wlf"] = law_json(s.wlf, [](auto& x, auto&& f) { wlf_values(x, f); });
  j["arrhenius"] = law_json(s.arrhenius, [](auto& x, auto&& f) { arrhenius_values(x, f); });
  json collapse = {{"metric", kMetric}, {"before", json::array()}, {"after", json::array()}};
  for (const auto& q : s.quality_before) collapse["before"].push_back(quality_json(q));
  for (const auto& q : s.quality_after) collapse["after"].push_back(quality_json(q));
  if (s.physics_quality) {
    collapse["physics"] = quality_json(*s.physics_quality);
    collapse["physics"]["log10_noise"] = json_number(s.physics_log10_noise);
  }
  j["collapse"] = std::move(collapse);
  j["reference"] = {{"anchor_state", s.anchor_state ? json(*s.anchor_state) : json(nullptr)},
                    {"method", s.reference_method}};
  json states = json::array();
  for (const auto& st : s.states) {
    json e = write_object(st.shift, [](auto& x, auto&& f) { shift_keys(x, f); });
    e["left_out"] = detail::left_out_json(st.left_out);
    e["eta0_uncertainty"] = nullptr;
    if (st.eta0) {
      e["eta0_uncertainty"] = write_object(*st.eta0, [](auto& x, auto&& f) { eta0_keys(x, f); });
      e["eta0_uncertainty"]["propagated_into"] = kEta0PropagatedInto;
    }
    states.push_back(std::move(e));
  }
  j["states"] = std::move(states);
  j["fit"] = s.fit ? write_object(*s.fit, [](auto& x, auto&& f) { fit_keys(x, f); }) : json();
  if (s.provenance) j["provenance"] = flow_provenance_json(*s.provenance);
  return j;
}

std::string shifts_csv(const MasterCurveSummary& s) {
  std::vector<ShiftRow> rows;
  for (const auto& st : s.states) {
    const flow::StateShift& x = st.shift;
    rows.push_back({.temperature_C = x.temperature_C,
                    .log10_aT = x.log10_aT,
                    .log10_aT_stderr = x.log10_aT_stderr,
                    .log10_bT = x.log10_bT,
                    .log10_bT_stderr = x.log10_bT_stderr});
  }
  return to_csv(rows);
}

std::string master_curve_csv(const MasterCurveRun& run) {
  const auto& states = run.states;
  const auto& shifts = run.summary.states;
  const auto factors = [&](std::size_t k) {
    return std::pair{std::pow(10.0, shifts[k].shift.log10_aT),
                     std::pow(10.0, shifts[k].shift.log10_bT)};
  };
  constexpr double kEmpty = std::numeric_limits<double>::quiet_NaN();
  if (!run.summary.physics) {
    std::vector<FreeMasterCurveRow> rows;
    for (std::size_t k = 0; k < states.size() && k < shifts.size(); ++k) {
      const auto& s = states[k];
      const auto [a, b] = factors(k);
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        const bool has2 = i < s.y2.size();
        rows.push_back({.temperature_C = s.temperature_C,
                        .x = s.x[i],
                        .y = s.y[i],
                        .y2 = has2 ? s.y2[i] : kEmpty,
                        .x_reduced = a * s.x[i],
                        .y_reduced = s.y[i] / b,
                        .y2_reduced = has2 ? s.y2[i] / b : kEmpty});
      }
    }
    return to_csv(rows);
  }
  std::vector<PhysicsMasterCurveRow> rows;
  for (std::size_t k = 0; k < run.relative.size() && k < shifts.size() && k < states.size(); ++k) {
    const auto& r = run.relative[k];
    const auto [a, b] = factors(k);
    for (std::size_t i = 0; i < r.size(); ++i) {
      const bool used = r.usable(i);
      rows.push_back({.temperature_C = states[k].temperature_C,
                      .stress_Pa = r.stress_Pa[i],
                      .eta_r = r.relative_viscosity[i],
                      .eta_r_stderr = r.stderr_with_eta0(i),
                      .stress_reduced_Pa = used ? a * r.stress_Pa[i] : kEmpty,
                      .eta_r_reduced = used ? r.relative_viscosity[i] / b : kEmpty,
                      .flags = r.flags[i]});
    }
  }
  return to_csv(rows);
}

std::string shift_law_csv(const MasterCurveRun& run) {
  std::vector<ShiftLawRow> rows;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& s : run.states) {
    if (!std::isfinite(s.temperature_C)) continue;
    lo = std::min(lo, s.temperature_C);
    hi = std::max(hi, s.temperature_C);
  }
  constexpr int kRows = 101;
  for (int k = 0; k < kRows && lo <= hi; ++k) {
    const double t = lo + (hi - lo) * k / (kRows - 1.0);
    rows.push_back({.temperature_C = t,
                    .log10_aT_wlf = run.summary.wlf.log10_aT(t),
                    .log10_aT_arrhenius = run.summary.arrhenius.log10_aT(t)});
  }
  return to_csv(rows);
}

Status write_master_curve(const std::filesystem::path& dir, const MasterCurveRun& run) {
  return detail::write_files(
      dir, {{kShiftsCsvFile, shifts_csv(run.summary)},
            {kMasterCurveCsvFile, master_curve_csv(run)},
            {kShiftLawCsvFile, shift_law_csv(run)},
            {"summary.json", master_curve_summary_json(run.summary).dump(2) + "\n"}});
}

Expected<MasterCurveSummary> parse_master_curve_summary(const json& j, const std::string& file) {
  SHEARREV_RETURN_IF_ERROR(detail::check_schema(j, file, kMasterCurveSchema, /*required=*/true));
  MasterCurveSummary s;
  SHEARREV_RETURN_IF_ERROR(read_object(j, file, s, [](auto& x, auto&& f) { summary_keys(x, f); }));
  std::string mode;
  json channels;
  SHEARREV_RETURN_IF_ERROR(
      read_object(j, file, s, [&](auto&, auto&& f) { f("mode", mode), f("channels", channels); }));
  s.physics = mode == "physics";
  if (!s.physics && channels.is_object()) {
    SHEARREV_RETURN_IF_ERROR(read_object(channels, file + ": channels", s,
                                         [](auto& x, auto&& f) { f("x", x.x), f("y", x.y); }));
    if (channels.contains("y2") && channels["y2"].is_string())
      s.y2 = channels["y2"].get<std::string>();
  }
  SHEARREV_RETURN_IF_ERROR(
      read_law(j, "wlf", "C1", file, s.wlf, [](auto& x, auto&& f) { wlf_values(x, f); }));
  SHEARREV_RETURN_IF_ERROR(read_law(j, "arrhenius", "Ea_over_R_K", file, s.arrhenius,
                                    [](auto& x, auto&& f) { arrhenius_values(x, f); }));
  if (const auto c = j.find("collapse"); c != j.end() && c->is_object()) {
    SHEARREV_RETURN_IF_ERROR(read_qualities(*c, "before", file, s.quality_before));
    SHEARREV_RETURN_IF_ERROR(read_qualities(*c, "after", file, s.quality_after));
    if (const auto p = c->find("physics"); p != c->end()) {
      s.physics_quality.emplace();
      SHEARREV_RETURN_IF_ERROR(read_quality(*p, file + ": collapse.physics", *s.physics_quality));
      SHEARREV_RETURN_IF_ERROR(
          read_object(*p, file + ": collapse.physics", s,
                      [](auto& x, auto&& f) { f("log10_noise", x.physics_log10_noise); }));
    }
  }
  if (const auto r = j.find("reference"); r != j.end()) {
    json anchor;
    SHEARREV_RETURN_IF_ERROR(read_object(*r, file + ": reference", s, [&](auto& x, auto&& f) {
      f("method", x.reference_method), f("anchor_state", anchor);
    }));
    if (anchor.is_number_unsigned()) s.anchor_state = anchor.get<std::size_t>();
  }
  const auto read_state = [&](const json& e, const std::string& at) -> Status {
    MasterCurveState st;
    SHEARREV_RETURN_IF_ERROR(
        read_object(e, at, st.shift, [](auto& x, auto&& f) { shift_keys(x, f); }));
    if (const auto l = e.find("left_out"); l != e.end()) {
      SHEARREV_RETURN_IF_ERROR(detail::read_left_out(*l, at + ".left_out", st.left_out));
    }
    if (const auto u = e.find("eta0_uncertainty"); u != e.end() && !u->is_null()) {
      st.eta0.emplace();
      SHEARREV_RETURN_IF_ERROR(read_object(*u, at + ".eta0_uncertainty", *st.eta0,
                                           [](auto& x, auto&& f) { eta0_keys(x, f); }));
    }
    s.states.push_back(std::move(st));
    return Status::ok();
  };
  SHEARREV_RETURN_IF_ERROR(detail::read_array(j, "states", file + ": ", read_state));
  if (const auto fit = j.find("fit"); fit != j.end() && !fit->is_null()) {
    s.fit.emplace();
    SHEARREV_RETURN_IF_ERROR(
        read_object(*fit, file + ": fit", *s.fit, [](auto& x, auto&& f) { fit_keys(x, f); }));
  }
  SHEARREV_RETURN_IF_ERROR(detail::read_provenance(j, file, s.provenance));
  return s;
}

Expected<MasterCurveSummary> read_master_curve(const std::filesystem::path& dir) {
  const std::string file = (dir / "summary.json").string();
  SHEARREV_ASSIGN_OR_RETURN(
      const json j, detail::read_json_file(file, "the summary.json of `shearrev mastercurve`"));
  return parse_master_curve_summary(j, file);
}

}  // namespace shearrev::results
