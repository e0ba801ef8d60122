#pragma once
/// summary.json provenance.options of `shearrev eta0`, `mastercurve` and `onset`: the effective
/// options of a run, one struct per command, each with one field list `visit(o, f)` of
/// `f(key, field)` calls (as reversal::ReversalOptions::visit) that drives both the JSON
/// (options_json) and its read-back (read_options), so a key cannot be written and not read, or
/// the reverse. Key names are the contract (byte-compatible with the files written before the
/// lists). An optional value absent is null; a key missing on reading keeps the field's default;
/// a key of the wrong type is a one-line error naming the key and what was expected.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "core/status.hpp"

namespace shearrev::results {

/// True for std::optional<T>: an option whose absence is a value (null in provenance).
template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};

/// `shearrev eta0`.
struct Eta0RunOptions {
  std::string model;                            ///< arrhenius | vft | wlf | cheng
  std::optional<double> tref_C;                 ///< reference temperature [degC]; null = mean
  double torque_resolution_N_m = 1e-7;          ///< [N m], points below are flagged
  double stress_per_torque_Pa_per_N_m = 0.0;    ///< geometry factor [Pa per N m]; 0 = unknown
  std::optional<double> T0_fixed_K;             ///< VFT/WLF: T0 fixed [K]
  std::optional<double> T0_prior_K;             ///< VFT/WLF: Gaussian prior centre on T0 [K]
  double T0_prior_sigma_K = 10.0;               ///< its standard deviation [K]
  double merge_tolerance_K = 0.5;               ///< states within this are merged [K]
  std::string plateau = "auto";                 ///< auto | offset | median | mean
  std::string plateau_method;                   ///< the estimator in words
  bool strict = false;                          ///< non-positive points are an error
  std::vector<double> temperatures;             ///< --temperatures, in block order [degC]
  std::vector<std::string> block_temperatures;  ///< --block-temperature NAME=T

  template <class Self, class F>
  static void visit(Self& o, F&& f) {
    f("model", o.model), f("tref_C", o.tref_C), f("torque_resolution_N_m", o.torque_resolution_N_m);
    f("stress_per_torque_Pa_per_N_m", o.stress_per_torque_Pa_per_N_m);
    f("T0_fixed_K", o.T0_fixed_K), f("T0_prior_K", o.T0_prior_K);
    f("T0_prior_sigma_K", o.T0_prior_sigma_K), f("merge_tolerance_K", o.merge_tolerance_K);
    f("plateau", o.plateau), f("plateau_method", o.plateau_method), f("strict", o.strict);
    f("temperatures", o.temperatures), f("block_temperatures", o.block_temperatures);
  }
};

/// `shearrev mastercurve` (with flow::MasterCurveOptions' fit settings).
struct MasterCurveRunOptions {
  std::string mode = "free";                    ///< free | physics
  std::string x, y;                             ///< free mode: the channels
  std::optional<std::string> y2;                ///< free mode: the second y channel, if any
  bool vertical = false;                        ///< vertical shifts bT fitted too
  bool horizontal = true;                       ///< horizontal shifts aT fitted
  bool drop_nonpositive = false;                ///< points <= 0 dropped before fitting
  bool strict = false;                          ///< non-positive points are an error
  std::string nonpositive_points;               ///< what happened to them, in words
  std::vector<double> temperatures;             ///< --temperatures, in block order [degC]
  std::vector<std::string> block_temperatures;  ///< --block-temperature NAME=T
  double tref_C = 0.0;                          ///< reference temperature [degC]
  std::optional<double> eta0_Pa_s;              ///< physics: a constant eta0 [Pa s]
  std::optional<double> eta0_stderr_Pa_s;       ///< its standard error [Pa s]
  std::optional<std::string> solvent;           ///< physics: the eta0 summary.json
  double torque_resolution_N_m = 1e-7;          ///< [N m]
  double max_abs_log10_shift = 8.0;             ///< flow::MasterCurveOptions [decades]
  std::size_t min_overlap_points = 3;           ///< flow::MasterCurveOptions
  double knots_per_decade = 4.0;                ///< flow::MasterCurveOptions
  double smoothing = 1e-3;                      ///< flow::MasterCurveOptions
  double merge_tolerance_K = 0.5;               ///< states within this are merged [K]

  template <class Self, class F>
  static void visit(Self& o, F&& f) {
    f("mode", o.mode), f("x", o.x), f("y", o.y), f("y2", o.y2), f("vertical", o.vertical);
    f("horizontal", o.horizontal), f("drop_nonpositive", o.drop_nonpositive);
    f("strict", o.strict), f("nonpositive_points", o.nonpositive_points);
    f("temperatures", o.temperatures), f("block_temperatures", o.block_temperatures);
    f("tref_C", o.tref_C), f("eta0_Pa_s", o.eta0_Pa_s), f("eta0_stderr_Pa_s", o.eta0_stderr_Pa_s);
    f("solvent", o.solvent), f("torque_resolution_N_m", o.torque_resolution_N_m);
    f("max_abs_log10_shift", o.max_abs_log10_shift), f("min_overlap_points", o.min_overlap_points);
    f("knots_per_decade", o.knots_per_decade), f("smoothing", o.smoothing);
    f("merge_tolerance_K", o.merge_tolerance_K);
  }
};

/// `shearrev onset` (with the Wyart-Cates fit's and the onset estimate's settings).
struct OnsetRunOptions {
  std::optional<double> eta0_Pa_s;              ///< a constant eta0 [Pa s]
  std::optional<double> eta0_stderr_Pa_s;       ///< its standard error [Pa s]
  std::optional<std::string> solvent;           ///< the eta0 summary.json
  std::optional<double> phi;                    ///< volume fraction [-]
  std::string model = "wc";                     ///< wc (Wyart-Cates)
  std::string form = "exponential";             ///< exponential | stretched
  double beta = 1.0;                            ///< stretched-exponent [-]
  bool fit_beta = false;                        ///< beta fitted
  bool fit_amplitude = false;                   ///< the amplitude fitted
  std::size_t n_starts = 5;                     ///< fit::WyartCatesOptions sigma* starts
  std::string component;                        ///< the reversal component (rates tables)
  nlohmann::json sim;                           ///< {path, sha256} of --sim, or null
  std::optional<double> radius_m;               ///< particle radius [m]
  bool fit_viscosity_factor = false;            ///< simulation match: viscosity factor fitted
  double torque_resolution_N_m = 1e-7;          ///< [N m]
  double slope_threshold = 0.1;                 ///< d ln eta_r / d ln sigma of the onset [-]
  std::size_t bootstrap_replicas = 200;         ///< fit::OnsetOptions n_bootstrap
  std::uint64_t seed = 1;                       ///< of the bootstrap
  bool strict = false;                          ///< non-positive points are an error
  std::vector<double> temperatures;             ///< --temperatures, in block order [degC]
  std::vector<std::string> block_temperatures;  ///< --block-temperature NAME=T
  double merge_tolerance_K = 0.5;               ///< states within this are merged [K]

  template <class Self, class F>
  static void visit(Self& o, F&& f) {
    f("eta0_Pa_s", o.eta0_Pa_s), f("eta0_stderr_Pa_s", o.eta0_stderr_Pa_s);
    f("solvent", o.solvent), f("phi", o.phi), f("model", o.model), f("form", o.form);
    f("beta", o.beta), f("fit_beta", o.fit_beta), f("fit_amplitude", o.fit_amplitude);
    f("n_starts", o.n_starts), f("component", o.component), f("sim", o.sim);
    f("radius_m", o.radius_m), f("fit_viscosity_factor", o.fit_viscosity_factor);
    f("torque_resolution_N_m", o.torque_resolution_N_m), f("slope_threshold", o.slope_threshold);
    f("bootstrap_replicas", o.bootstrap_replicas), f("seed", o.seed), f("strict", o.strict);
    f("temperatures", o.temperatures), f("block_temperatures", o.block_temperatures);
    f("merge_tolerance_K", o.merge_tolerance_K);
  }
};

/// provenance.options of one of the structs above: every field of its list.
[[nodiscard]] nlohmann::json options_json(const Eta0RunOptions& o);
[[nodiscard]] nlohmann::json options_json(const MasterCurveRunOptions& o);
[[nodiscard]] nlohmann::json options_json(const OnsetRunOptions& o);

/// {path, sha256} of an input file named in the options (onset's `sim`).
[[nodiscard]] nlohmann::json file_reference_json(const std::string& path,
                                                 const std::string& sha256);

/// The struct back from provenance.options; `where` names the file in errors.
template <class Options>
[[nodiscard]] Expected<Options> read_options(const nlohmann::json& j, const std::string& where);

}  // namespace shearrev::results
