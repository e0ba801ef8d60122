#include "calibration/solvent.hpp"

#include <cmath>

namespace shearrev::calibration {
namespace {
constexpr double kKelvinOffset = 273.15;
constexpr double kChengMinC = 0.0;
constexpr double kChengMaxC = 100.0;

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

// Cheng (2008), docs/physics.md section 4.2: viscosities of water and glycerol [mPa s] and the
// mixing exponent alpha at T [degC].
double cheng_water_mPa_s(double t) {
  return 1.790 * std::exp((-1230.0 - t) * t / (36100.0 + 360.0 * t));
}
double cheng_glycerol_mPa_s(double t) {
  return 12100.0 * std::exp((-1233.0 + t) * t / (9900.0 + 70.0 * t));
}
double cheng_mix_mPa_s(double c, double t) {
  const double a = 0.705 - 0.0017 * t;
  const double b = (4.9 + 0.036 * t) * std::pow(a, 2.5);
  const double denominator = a * c + b * (1.0 - c);
  const double alpha = 1.0 - c + a * b * c * (1.0 - c) / denominator;
  return std::pow(cheng_water_mPa_s(t), alpha) * std::pow(cheng_glycerol_mPa_s(t), 1.0 - alpha);
}

Status check_cheng_temperature(double temperature_C) {
  if (!(temperature_C >= kChengMinC && temperature_C <= kChengMaxC)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "temperature {} C is outside the validity range of Cheng's glycerol-water "
                      "formula (0 to 100 C)",
                      temperature_C);
  }
  return Status::ok();
}
}  // namespace

Status SolventSpec::validate() const {
  auto bad = [&](const char* key, double value, const char* rule) -> Status {
    return make_error(ErrorCode::kInvalidArgument, "solvent.{} = {} (model \"{}\"); expected {}",
                      key, value, model, rule);
  };
  if (model == "constant") {
    if (!finite_positive(eta0_Pa_s))
      return bad("eta0_Pa_s", eta0_Pa_s, "a positive viscosity [Pa s]");
  } else if (model == "arrhenius") {
    if (!finite_positive(eta_ref_Pa_s)) {
      return bad("eta_ref_Pa_s", eta_ref_Pa_s, "a positive viscosity [Pa s]");
    }
    if (!std::isfinite(T_ref_C) || !(T_ref_C > -kKelvinOffset)) {
      return bad("T_ref_C", T_ref_C, "a temperature above absolute zero [degC]");
    }
    if (!std::isfinite(Ea_over_R_K)) return bad("Ea_over_R_K", Ea_over_R_K, "a finite number [K]");
  } else if (model == "vft") {
    if (!finite_positive(A_Pa_s)) return bad("A_Pa_s", A_Pa_s, "a positive viscosity [Pa s]");
    if (!std::isfinite(B_K)) return bad("B_K", B_K, "a finite number [K]");
    if (!std::isfinite(T0_K) || T0_K < 0.0) return bad("T0_K", T0_K, "a temperature >= 0 K");
  } else if (model == "cheng") {
    if (!(glycerol_mass_fraction >= 0.0 && glycerol_mass_fraction <= 1.0)) {
      return bad("glycerol_mass_fraction", glycerol_mass_fraction, "a mass fraction in [0, 1]");
    }
  } else {
    return make_error(ErrorCode::kInvalidArgument,
                      "solvent.model = \"{}\"; expected \"constant\", \"arrhenius\", \"vft\" or "
                      "\"cheng\"",
                      model);
  }
  return Status::ok();
}

Expected<double> cheng_viscosity(double mass_fraction, double temperature_C) {
  if (!(mass_fraction >= 0.0 && mass_fraction <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "glycerol mass fraction {}; expected a value in [0, 1]", mass_fraction);
  }
  SHEARREV_RETURN_IF_ERROR(check_cheng_temperature(temperature_C));
  return 1e-3 * cheng_mix_mPa_s(mass_fraction, temperature_C);
}

Expected<double> cheng_mass_fraction(double eta0_Pa_s, double temperature_C) {
  SHEARREV_RETURN_IF_ERROR(check_cheng_temperature(temperature_C));
  const double target = 1e3 * eta0_Pa_s;
  const double lo_mu = cheng_mix_mPa_s(0.0, temperature_C);
  const double hi_mu = cheng_mix_mPa_s(1.0, temperature_C);
  if (!(target >= lo_mu && target <= hi_mu)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "viscosity {} Pa s at {} C is outside the glycerol-water range {:.4g} to "
                      "{:.4g} Pa s",
                      eta0_Pa_s, temperature_C, 1e-3 * lo_mu, 1e-3 * hi_mu);
  }
  // Hand-written bisection: the mixture viscosity rises monotonically with C_m on [0, 1], so 40
  // halvings reach 1e-12; not worth linking GSL's root finders into this module for that.
  double lo = 0.0;
  double hi = 1.0;
  for (int i = 0; i < 60 && hi - lo > 1e-13; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (cheng_mix_mPa_s(mid, temperature_C) < target) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

Expected<double> solvent_viscosity(const SolventSpec& spec, double temperature_C) {
  SHEARREV_RETURN_IF_ERROR(spec.validate());
  if (spec.model == "constant") return spec.eta0_Pa_s;
  if (!std::isfinite(temperature_C) || !(temperature_C > -kKelvinOffset)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "temperature {} C; expected a temperature above absolute zero",
                      temperature_C);
  }
  const double t_K = temperature_C + kKelvinOffset;
  if (spec.model == "arrhenius") {
    const double t_ref_K = spec.T_ref_C + kKelvinOffset;
    return spec.eta_ref_Pa_s * std::exp(spec.Ea_over_R_K * (1.0 / t_K - 1.0 / t_ref_K));
  }
  if (spec.model == "vft") {
    if (!(t_K > spec.T0_K)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "temperature {} C ({} K) is not above the VFT T0_K = {} K", temperature_C,
                        t_K, spec.T0_K);
    }
    return spec.A_Pa_s * std::exp(spec.B_K / (t_K - spec.T0_K));
  }
  return cheng_viscosity(spec.glycerol_mass_fraction, temperature_C);
}

Expected<Eta0Choice> resolve_eta0(std::optional<double> eta0_option,
                                  std::optional<double> temperature_option,
                                  const Properties& file_properties,
                                  const std::optional<SolventSpec>& solvent,
                                  std::string_view file_name) {
  Eta0Choice choice;
  // The temperature is recorded whenever it is known, even when --eta0 decides eta0.
  std::string temperature_source;
  if (temperature_option) {
    if (!std::isfinite(*temperature_option) || !(*temperature_option > -kKelvinOffset)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "--temperature {}; expected a temperature in degC above absolute zero",
                        *temperature_option);
    }
    choice.temperature_C = *temperature_option;
    temperature_source = "--temperature";
  } else if (file_properties.contains("temperature_C")) {
    const auto t = file_properties.get_number("temperature_C");
    if (!t || !(*t > -kKelvinOffset)) {
      return make_error(ErrorCode::kParse,
                        "{}: metadata temperature_C = \"{}\"; expected a temperature in degC "
                        "(or pass --temperature C)",
                        file_name, file_properties.get("temperature_C").value_or(""));
    }
    choice.temperature_C = *t;
    temperature_source = "file metadata";
  }

  if (eta0_option) {
    if (!finite_positive(*eta0_option)) {
      return make_error(ErrorCode::kInvalidArgument,
                        "--eta0 {}; expected a positive viscosity in Pa s", *eta0_option);
    }
    choice.eta0_Pa_s = *eta0_option;
    choice.source = "--eta0";
    return choice;
  }
  if (solvent && solvent->model == "constant") {
    SHEARREV_ASSIGN_OR_RETURN(choice.eta0_Pa_s, solvent_viscosity(*solvent, 0.0));
    choice.source = "constant solvent model of the profile";
    return choice;
  }
  if (solvent && choice.temperature_C) {
    auto eta = solvent_viscosity(*solvent, *choice.temperature_C);
    if (!eta) {
      return eta.error().with_context(fmt::format(
          "{}: solvent viscosity at the temperature from {}", file_name, temperature_source));
    }
    choice.eta0_Pa_s = *eta;
    choice.source = fmt::format("{} at {:.1f} C from {}", solvent->model, *choice.temperature_C,
                                temperature_source);
    return choice;
  }
  if (solvent) {
    return make_error(
        ErrorCode::kNotFound,
        "{}: the profile's solvent model \"{}\" needs the sample temperature, and the "
        "file has no temperature_C metadata; pass --temperature C or --eta0 PA_S",
        file_name, solvent->model);
  }
  if (choice.temperature_C) {
    return make_error(
        ErrorCode::kNotFound,
        "{}: the temperature is known ({} C from {}) but the profile has no [solvent] "
        "model to turn it into a viscosity; pass --eta0 PA_S or add [solvent] to "
        "the profile",
        file_name, *choice.temperature_C, temperature_source);
  }
  return make_error(ErrorCode::kNotFound,
                    "{}: no solvent viscosity: pass --eta0 PA_S, or add a [solvent] model to the "
                    "profile and give the temperature (--temperature C or file metadata "
                    "temperature_C)",
                    file_name);
}

}  // namespace shearrev::calibration
