// libFuzzer target: result files read back (lib/results). Any bytes as a reversal summary.json,
// as a simulate summary.json, as the summary.json of eta0, mastercurve and onset (each written
// back, it reads back the same), as comparison.json, as rates.csv and as eta_rev.csv: an error or a
// value, never a crash, a hang or an exception; the provenance options read back when present; a
// value read back is self-consistent (rows of finite counts, curves of one rate sign each, +1 or
// -1) and an error is one line naming the file.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "results/comparison.hpp"
#include "results/eta0_fit.hpp"
#include "results/eta_rev_curve.hpp"
#include "results/master_curve.hpp"
#include "results/onset_fit.hpp"
#include "results/rates_table.hpp"
#include "results/reversal_run.hpp"
#include "results/simulation_run.hpp"
#include "results/sweep.hpp"

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "invariant broken: %s: %s\n", what, detail.c_str());
  std::abort();
}

void check_error(const shearrev::Error& e, const std::string& file) {
  if (e.message.rfind(file, 0) != 0) fail("error does not start with the file", e.message);
  if (e.message.find('\n') != std::string::npos) fail("error is not one line", e.message);
}

// Parsed as a summary of one kind: an error naming the file, or a value whose written form
// reads back to the same written form.
template <class Parse, class Write>
void round_trip(const nlohmann::json& j, const std::string& file, Parse parse, Write write) {
  auto value = parse(j, file);
  if (!value) {
    check_error(value.error(), file);
    return;
  }
  const nlohmann::json once = write(*value);
  auto again = parse(once, file);
  if (!again) fail("written summary does not read back", again.error().message);
  if (write(*again).dump() != once.dump()) fail("summary round trip", once.dump().substr(0, 200));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto summary = shearrev::results::parse_reversal_summary(text, "fuzz/summary.json");
  if (summary && summary->options_json) {
    (void)shearrev::results::reversal_options_from_json(*summary->options_json);
  }
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!j.is_discarded()) {
    auto cmp = shearrev::results::parse_comparison(j, "fuzz/comparison.json");
    if (!cmp) {
      check_error(cmp.error(), "fuzz/comparison.json");
    } else {
      (void)shearrev::results::comparison_csv(*cmp);
    }
    auto sim = shearrev::results::parse_simulation_summary(j, "fuzz/sim.json");
    if (!sim) {
      check_error(sim.error(), "fuzz/sim.json");
    } else {
      const nlohmann::json once = shearrev::results::simulation_summary_json(*sim);
      auto again = shearrev::results::parse_simulation_summary(once, "fuzz/sim.json");
      if (!again) fail("written summary does not read back", again.error().message);
      if (shearrev::results::simulation_summary_json(*again).dump() != once.dump()) {
        fail("summary round trip", once.dump().substr(0, 200));
      }
    }
  }
  if (!j.is_discarded()) {
    namespace r = shearrev::results;
    round_trip(j, "fuzz/eta0.json", r::parse_eta0_summary, r::eta0_summary_json);
    round_trip(j, "fuzz/mastercurve.json", r::parse_master_curve_summary,
               r::master_curve_summary_json);
    round_trip(j, "fuzz/onset.json", r::parse_onset_summary, r::onset_summary_json);
    round_trip(j, "fuzz/sweep.json", r::parse_sweep, r::sweep_json);
    round_trip(j, "fuzz/run.json", r::parse_sweep_run, r::sweep_run_json);
  }
  (void)shearrev::results::looks_like_rates_table(text);
  auto rates = shearrev::results::parse_rates_table(text, "fuzz/rates.csv");
  if (!rates) check_error(rates.error(), "fuzz/rates.csv");
  auto curves = shearrev::results::parse_eta_rev_curve(text, "fuzz/eta_rev.csv");
  if (!curves) {
    check_error(curves.error(), "fuzz/eta_rev.csv");
  } else {
    for (std::size_t k = 0; k < curves->size(); ++k) {
      const auto& c = (*curves)[k];
      if (c.rate_sign != 1 && c.rate_sign != -1) fail("rate sign", std::to_string(c.rate_sign));
      if (c.bins.empty()) fail("empty curve", std::to_string(k));
      if (k > 0 && (*curves)[k - 1].rate_sign == c.rate_sign) fail("split curve", "");
    }
  }
  return 0;
}
