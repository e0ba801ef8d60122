#include "results/schema.hpp"

#include "results/comparison.hpp"
#include "results/eta0_fit.hpp"
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"
#include "results/reversal_run.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"

namespace shearrev::results {

std::string schema_of(const nlohmann::json& j) {
  if (!j.is_object()) return "";
  const auto it = j.find(kSchemaKey);
  return it != j.end() && it->is_string() ? it->get<std::string>() : std::string();
}

const std::vector<std::string>& known_schemas() {
  static const std::vector<std::string> schemas = {
      kReversalSchema,   kMasterCurveSchema, kEta0Schema, kOnsetSchema,
      kSimulationSchema, kComparisonSchema,  kSweepSchema};
  return schemas;
}

}  // namespace shearrev::results
