// Fuzzes the restart.h5 checkpoint reader, results::checkpoint_from_dataset and
// results::state_from_dataset (lib/results/sim_checkpoint.cpp), on the Dataset level: the HDF5
// byte layout is fuzz_hdf5's job. A valid checkpoint (a few particles, contacts, samples and a
// steady summary) is built, then the input bytes mutate it: properties deleted or replaced by
// arbitrary text (numbers, NaN, inf, huge, negative, non-integral counts, broken JSON), blocks
// and channels deleted, renamed, truncated, lengthened or filled with arbitrary doubles. Checked
// invariants:
//   - no crash, no sanitizer report, no exception;
//   - an error is one line that starts with the file name;
//   - a success is self-consistent: positions, radii and every per-particle channel of equal
//     length, contact indices in range and ordered, finite scalars, a positive stiffness and
//     planned strain; and it writes back and reads again to the same checkpoint (the round
//     trip a continued run relies on).
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "results/sim_checkpoint.hpp"

namespace {
using namespace shearrev;

constexpr const char* kFile = "fuzz/restart.h5";

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "invariant broken: %s: %s\n", what, detail.c_str());
  std::abort();
}

sim::SimulationState small_state(double shift) {
  sim::SimulationState s;
  for (int i = 0; i < 4; ++i) {
    s.positions.push_back({1.0 + i + shift, 2.0 - 0.5 * i, 0.25 * i});
    s.radii.push_back(i % 2 == 0 ? 1.0 : 1.4);
    s.list_positions.push_back(s.positions.back());
    s.nonaffine_displacement.push_back({0.01 * i, 0.0, -0.02});
    s.factor_positions.push_back(s.positions.back());
  }
  s.box_size = {8.0, 8.0, 8.0};
  s.strain = 0.3 + shift;
  s.time = 0.3;
  s.steps = 123;
  s.contacts = {{0, 1, {0.01, 0.0, 0.002}}, {1, 3, {0.0, -0.003, 0.0}}};
  s.list_strain = 0.25;
  s.strain_travel = 0.05;
  s.factor_strain = 0.28;
  s.last_pcg_iterations = 3;
  s.factor_kt_dt = 0.01;
  s.factor_sticking = {{0, 1}};
  s.last_dt = 1e-3;
  return s;
}

const Dataset& valid_checkpoint() {
  static const Dataset d = [] {
    results::SimCheckpoint c;
    c.progress.state = small_state(0.0);
    c.initial = small_state(0.5);
    c.progress.normal_stiffness = 1e4;
    c.progress.diagnostics.steps = 123;
    c.progress.segment = 2;
    c.progress.segment_strain = 0.1;
    c.progress.next_output = 4;
    c.progress.strain_travelled = 0.5;
    c.progress.planned_strain = 1.0;
    c.progress.warnings = {"a warning"};
    for (int k = 0; k < 5; ++k) {
      sim::RunSample r;
      r.segment = k / 2;
      r.leg = k - 1;
      r.segment_strain = 0.02 * k;
      r.steady = k > 2;
      r.stress.eta_r = 10.0 + k;
      c.progress.samples.push_back(r);
    }
    c.progress.steady.push_back({});
    c.config_json = R"({"simulation":{"phi":0.5},"restart":""})";
    c.preamble_warnings = {"packing"};
    return results::checkpoint_to_dataset(c);
  }();
  return d;
}

std::string fmtlike(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

std::string fuzzed_text(FuzzedDataProvider& fdp) {
  switch (fdp.ConsumeIntegralInRange(0, 9)) {
    case 0:
      return "nan";
    case 1:
      return "-inf";
    case 2:
      return "1e308";
    case 3:
      return "-1";
    case 4:
      return "2.5";
    case 5:
      return "[1,2";
    case 6:
      return std::to_string(fdp.ConsumeIntegral<std::int64_t>());
    case 7:
      return fmtlike(fdp.ConsumeFloatingPoint<double>());
    default:
      return fdp.ConsumeRandomLengthString(24);
  }
}

void mutate(Dataset& d, FuzzedDataProvider& fdp) {
  const int edits = fdp.ConsumeIntegralInRange(0, 6);
  for (int e = 0; e < edits && fdp.remaining_bytes() > 0; ++e) {
    switch (fdp.ConsumeIntegralInRange(0, 7)) {
      case 0: {  // delete a property
        const auto& entries = d.properties.entries();
        if (entries.empty()) break;
        const std::string key =
            entries[fdp.ConsumeIntegralInRange<std::size_t>(0, entries.size() - 1)].first;
        d.properties.erase(key);
        break;
      }
      case 1: {  // replace a property's value
        const auto& entries = d.properties.entries();
        if (entries.empty()) break;
        const std::string key =
            entries[fdp.ConsumeIntegralInRange<std::size_t>(0, entries.size() - 1)].first;
        d.properties.set(key, fuzzed_text(fdp));
        break;
      }
      case 2: {  // delete or rename a block
        if (d.blocks.empty()) break;
        const auto b = fdp.ConsumeIntegralInRange<std::size_t>(0, d.blocks.size() - 1);
        if (fdp.ConsumeBool()) {
          d.blocks.erase(d.blocks.begin() + static_cast<std::ptrdiff_t>(b));
        } else {
          d.blocks[b].name = fdp.ConsumeRandomLengthString(16);
        }
        break;
      }
      default: {  // a channel: delete, rename, resize, or overwrite values
        if (d.blocks.empty()) break;
        Block& block = d.blocks[fdp.ConsumeIntegralInRange<std::size_t>(0, d.blocks.size() - 1)];
        if (block.channels.empty()) break;
        const auto c = fdp.ConsumeIntegralInRange<std::size_t>(0, block.channels.size() - 1);
        Channel& ch = block.channels[c];
        switch (fdp.ConsumeIntegralInRange(0, 4)) {
          case 0:
            block.channels.erase(block.channels.begin() + static_cast<std::ptrdiff_t>(c));
            break;
          case 1:
            ch.name = fdp.ConsumeRandomLengthString(12);
            break;
          case 2:
            ch.samples.resize(fdp.ConsumeIntegralInRange<std::size_t>(0, 8));
            ch.count = ch.samples.size();
            break;
          default:
            for (auto& v : ch.samples) {
              if (fdp.ConsumeBool()) v = fdp.ConsumeFloatingPoint<double>();
            }
        }
      }
    }
  }
}

void check_state(const sim::SimulationState& s, const char* which) {
  const std::size_t n = s.positions.size();
  if (s.radii.size() != n) fail("radii and positions differ in length", which);
  if (!s.list_positions.empty() &&
      (s.list_positions.size() != n || s.nonaffine_displacement.size() != n)) {
    fail("list channels of the wrong length accepted", which);
  }
  if (!s.factor_positions.empty() && s.factor_positions.size() != n) {
    fail("factor positions of the wrong length accepted", which);
  }
  for (const auto& c : s.contacts) {
    if (!(c.first >= 0 && c.second > c.first && c.second < static_cast<std::int32_t>(n))) {
      fail("contact indices out of range accepted", which);
    }
  }
  for (const auto& [i, j] : s.factor_sticking) {
    if (!(i >= 0 && j > i && j < static_cast<std::int32_t>(n))) {
      fail("sticking indices out of range accepted", which);
    }
  }
  for (double v : {s.box_size.x, s.box_size.y, s.box_size.z, s.strain, s.time}) {
    if (!std::isfinite(v)) fail("non-finite state scalar accepted", which);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider fdp(data, size);
  Dataset d = valid_checkpoint();
  mutate(d, fdp);
  auto check_error = [](const Error& e) {
    if (e.message.rfind(std::string(kFile) + ": ", 0) != 0) {
      fail("error does not start with the file", e.message);
    }
    if (e.message.find('\n') != std::string::npos) fail("error is not one line", e.message);
  };
  const auto state = results::state_from_dataset(d, kFile);
  if (!state) {
    check_error(state.error());
  } else {
    check_state(*state, "state");
  }
  const auto c = results::checkpoint_from_dataset(d, kFile);
  if (!c) {
    check_error(c.error());
    return 0;
  }
  check_state(c->progress.state, "checkpoint state");
  check_state(c->initial, "initial state");
  const auto& p = c->progress;
  if (!(p.normal_stiffness > 0.0) || !(p.planned_strain > 0.0) || !(p.segment_strain >= 0.0) ||
      p.segment < 0 || !std::isfinite(p.strain_travelled)) {
    fail("inconsistent progress accepted", "");
  }
  // What was accepted writes back and reads again to the same checkpoint.
  const auto again = results::checkpoint_from_dataset(results::checkpoint_to_dataset(*c), kFile);
  if (!again) fail("an accepted checkpoint does not read back", again.error().message);
  if (again->progress.samples.size() != c->progress.samples.size() ||
      again->progress.steady.size() != c->progress.steady.size() ||
      again->progress.state.contacts.size() != c->progress.state.contacts.size() ||
      again->config_json != c->config_json) {
    fail("the round trip changed the checkpoint", "");
  }
  return 0;
}
