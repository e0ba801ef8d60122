#include "sim/params.hpp"

#include <cmath>

namespace shearrev::sim {

std::string_view to_string(FrictionModel model) {
  switch (model) {
    case FrictionModel::kNone:
      return "none";
    case FrictionModel::kCoulomb:
      return "coulomb";
    case FrictionModel::kCriticalLoad:
      return "clm";
  }
  return "?";
}

std::string_view to_string(LinearSolver solver) {
  switch (solver) {
    case LinearSolver::kCholmodSupernodal:
      return "cholmod";
    case LinearSolver::kEigenSimplicialLlt:
      return "eigen_llt";
    case LinearSolver::kEigenSimplicialLdlt:
      return "eigen_ldlt";
    case LinearSolver::kCholmodSimplicial:
      return "cholmod_simplicial";
  }
  return "?";
}

std::string_view to_string(FillOrdering ordering) {
  switch (ordering) {
    case FillOrdering::kAmd:
      return "amd";
    case FillOrdering::kMetis:
      return "metis";
    case FillOrdering::kNesdis:
      return "nesdis";
    case FillOrdering::kAuto:
      return "auto";
  }
  return "?";
}

Expected<FillOrdering> parse_ordering(std::string_view text) {
  if (text == "amd") return FillOrdering::kAmd;
  if (text == "metis") return FillOrdering::kMetis;
  if (text == "nesdis") return FillOrdering::kNesdis;
  if (text == "auto") return FillOrdering::kAuto;
  return make_error(ErrorCode::kInvalidArgument,
                    "ordering: '{}' is not an ordering (expected \"auto\", \"amd\", \"metis\" "
                    "or \"nesdis\")",
                    text);
}

std::string_view to_string(CorrectorSolve corrector) {
  switch (corrector) {
    case CorrectorSolve::kFactorize:
      return "factorize";
    case CorrectorSolve::kPcg:
      return "pcg";
    case CorrectorSolve::kPcgReuse:
      return "pcg_reuse";
    case CorrectorSolve::kCgJacobi:
      return "cg_jacobi";
  }
  return "?";
}

Expected<CorrectorSolve> parse_corrector(std::string_view text) {
  if (text == "factorize") return CorrectorSolve::kFactorize;
  if (text == "pcg") return CorrectorSolve::kPcg;
  if (text == "pcg_reuse") return CorrectorSolve::kPcgReuse;
  if (text == "cg_jacobi") return CorrectorSolve::kCgJacobi;
  return make_error(ErrorCode::kInvalidArgument,
                    "corrector: '{}' is not a corrector solve (expected \"factorize\", "
                    "\"pcg\", \"pcg_reuse\" or \"cg_jacobi\")",
                    text);
}

std::string_view to_string(ContactDashpot dashpot) {
  switch (dashpot) {
    case ContactDashpot::kLubrication:
      return "lubrication";
    case ContactDashpot::kLfdem:
      return "lfdem";
  }
  return "?";
}

Expected<ContactDashpot> parse_dashpot(std::string_view text) {
  if (text == "lubrication") return ContactDashpot::kLubrication;
  if (text == "lfdem") return ContactDashpot::kLfdem;
  return make_error(ErrorCode::kInvalidArgument,
                    "dashpot: '{}' is not a contact dashpot (expected \"lubrication\" or "
                    "\"lfdem\")",
                    text);
}

std::string_view to_string(LubricationStress stress) {
  switch (stress) {
    case LubricationStress::kVirial:
      return "virial";
    case LubricationStress::kStresslet:
      return "stresslet";
  }
  return "?";
}

Expected<LubricationStress> parse_lubrication_stress(std::string_view text) {
  if (text == "virial") return LubricationStress::kVirial;
  if (text == "stresslet") return LubricationStress::kStresslet;
  return make_error(ErrorCode::kInvalidArgument,
                    "lubrication_stress: '{}' is not a stress formula (expected \"virial\" or "
                    "\"stresslet\")",
                    text);
}

std::string_view to_string(TangentialSprings springs) {
  switch (springs) {
    case TangentialSprings::kExplicit:
      return "explicit";
    case TangentialSprings::kImplicit:
      return "implicit";
  }
  return "?";
}

Expected<TangentialSprings> parse_tangential_springs(std::string_view text) {
  if (text == "explicit") return TangentialSprings::kExplicit;
  if (text == "implicit") return TangentialSprings::kImplicit;
  return make_error(ErrorCode::kInvalidArgument,
                    "tangential_springs: '{}' is not a scheme (expected \"implicit\" or "
                    "\"explicit\")",
                    text);
}

Expected<FrictionModel> parse_friction_model(std::string_view text) {
  if (text == "none") return FrictionModel::kNone;
  if (text == "coulomb") return FrictionModel::kCoulomb;
  if (text == "clm") return FrictionModel::kCriticalLoad;
  return make_error(ErrorCode::kInvalidArgument,
                    "friction: '{}' is not a friction model (expected \"clm\", \"coulomb\" or "
                    "\"none\")",
                    text);
}

Expected<LinearSolver> parse_linear_solver(std::string_view text) {
  if (text == "cholmod") return LinearSolver::kCholmodSupernodal;
  if (text == "eigen_llt") return LinearSolver::kEigenSimplicialLlt;
  if (text == "eigen_ldlt") return LinearSolver::kEigenSimplicialLdlt;
  if (text == "cholmod_simplicial") return LinearSolver::kCholmodSimplicial;
  return make_error(ErrorCode::kInvalidArgument,
                    "solver: '{}' is not a solver (expected \"cholmod\", "
                    "\"cholmod_simplicial\", \"eigen_llt\" or \"eigen_ldlt\")",
                    text);
}

namespace {
Status check_range(std::string_view name, double value, double lo, double hi, bool lo_open,
                   bool hi_open) {
  const bool ok = std::isfinite(value) && (lo_open ? value > lo : value >= lo) &&
                  (hi_open ? value < hi : value <= hi);
  if (ok) return Status::ok();
  return make_error(ErrorCode::kInvalidArgument, "{} = {} is outside {}{}, {}{}", name, value,
                    lo_open ? "(" : "[", lo, hi, hi_open ? ")" : "]");
}
}  // namespace

Status SimulationParams::validate() const {
  if (n_particles < 2 || n_particles > 1000000) {
    return make_error(ErrorCode::kInvalidArgument, "n_particles = {} is outside [2, 1000000]",
                      n_particles);
  }
  SHEARREV_RETURN_IF_ERROR(check_range("phi", volume_fraction, 0.0, 0.70, true, true));
  SHEARREV_RETURN_IF_ERROR(check_range("size_ratio", size_ratio, 1.0, 10.0, false, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("large_volume_share", large_volume_share, 0.0, 1.0, false, false));
  SHEARREV_RETURN_IF_ERROR(check_range("mu", friction_coefficient, 0.0, 1e3, false, false));
  SHEARREV_RETURN_IF_ERROR(check_range("critical_load", critical_load, 0.0, 1e6, false, false));
  SHEARREV_RETURN_IF_ERROR(check_range("kn", normal_stiffness, 0.0, 1e9, true, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("kt_ratio", tangential_stiffness_ratio, 0.0, 10.0, true, false));
  if (overlap_target != 0.0) {
    SHEARREV_RETURN_IF_ERROR(check_range("overlap_target", overlap_target, 0.0, 0.2, true, false));
  }
  SHEARREV_RETURN_IF_ERROR(
      check_range("contact_relaxation_time", contact_relaxation_time, 0.0, 1.0, true, false));
  SHEARREV_RETURN_IF_ERROR(check_range("repulsive_force", repulsive_force, 0.0, 1e6, true, false));
  SHEARREV_RETURN_IF_ERROR(check_range("debye_length", debye_length, 0.0, 1.0, true, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("lubrication_regularization", lubrication_regularization, 0.0, 0.1, true, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("lubrication_cutoff", lubrication_cutoff, 0.0, 1.0, true, true));
  SHEARREV_RETURN_IF_ERROR(
      check_range("drag_coefficient", drag_coefficient, 0.0, 1.0, true, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("max_displacement", max_displacement, 0.0, 0.1, true, false));
  SHEARREV_RETURN_IF_ERROR(check_range("dt_max", dt_max, 0.0, 10.0, true, false));
  SHEARREV_RETURN_IF_ERROR(check_range("dt_min", dt_min, 0.0, dt_max, true, true));
  SHEARREV_RETURN_IF_ERROR(check_range("verlet_skin", verlet_skin, 0.0, 5.0, true, false));
  SHEARREV_RETURN_IF_ERROR(
      check_range("corrector_tolerance", corrector_tolerance, 0.0, 0.1, true, false));
  if (corrector_max_iterations < 1 || corrector_max_iterations > 1000) {
    return make_error(ErrorCode::kInvalidArgument,
                      "corrector_max_iterations = {} is outside [1, 1000]",
                      corrector_max_iterations);
  }
  if (threads < 1 || threads > 256) {
    return make_error(ErrorCode::kInvalidArgument, "threads = {} is outside [1, 256]", threads);
  }
  if (jacobi_max_iterations < 1 || jacobi_max_iterations > 100000) {
    return make_error(ErrorCode::kInvalidArgument,
                      "jacobi_max_iterations = {} is outside [1, 100000]", jacobi_max_iterations);
  }
  if (refactor_iterations < 1 || refactor_iterations > corrector_max_iterations) {
    return make_error(ErrorCode::kInvalidArgument,
                      "refactor_iterations = {} is outside [1, corrector_max_iterations = {}]",
                      refactor_iterations, corrector_max_iterations);
  }
  SHEARREV_RETURN_IF_ERROR(check_range("overlap_warning", overlap_warning, 0.0, 1.0, true, true));
  return Status::ok();
}

}  // namespace shearrev::sim
