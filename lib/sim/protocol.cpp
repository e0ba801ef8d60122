#include "sim/protocol.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include "core/cpu_clock.hpp"
#include "signal/statistics.hpp"

namespace shearrev::sim {

std::string_view to_string(Protocol protocol) {
  switch (protocol) {
    case Protocol::kSteady:
      return "steady";
    case Protocol::kReversal:
      return "reversal";
    case Protocol::kSweep:
      return "sweep";
  }
  return "?";
}

Expected<Protocol> parse_protocol(std::string_view text) {
  if (text == "steady") return Protocol::kSteady;
  if (text == "reversal") return Protocol::kReversal;
  if (text == "sweep") return Protocol::kSweep;
  return make_error(ErrorCode::kInvalidArgument,
                    "protocol: '{}' is not a protocol (expected \"steady\", \"reversal\" or "
                    "\"sweep\")",
                    text);
}

Status ProtocolParams::validate() const {
  auto positive = [](std::string_view name, double v) -> Status {
    if (std::isfinite(v) && v > 0.0) return Status::ok();
    return make_error(ErrorCode::kInvalidArgument, "{} = {} must be finite and > 0", name, v);
  };
  if (protocol == Protocol::kSweep) {
    if (shear_rates.empty()) {
      return make_error(ErrorCode::kInvalidArgument,
                        "shear_rates: a sweep needs at least one rate");
    }
    for (std::size_t k = 0; k < shear_rates.size(); ++k) {
      SHEARREV_RETURN_IF_ERROR(positive(fmt::format("shear_rates[{}]", k), shear_rates[k]));
    }
  } else {
    SHEARREV_RETURN_IF_ERROR(positive("shear_rate", shear_rate));
  }
  SHEARREV_RETURN_IF_ERROR(positive("strain", strain));
  SHEARREV_RETURN_IF_ERROR(positive("output_interval", output_interval));
  SHEARREV_RETURN_IF_ERROR(positive("first_log_strain", first_log_strain));
  if (!(equilibration_strain >= 0.0) || !std::isfinite(equilibration_strain)) {
    return make_error(ErrorCode::kInvalidArgument, "equilibration_strain = {} must be >= 0",
                      equilibration_strain);
  }
  if (protocol == Protocol::kReversal && reversals < 1) {
    return make_error(ErrorCode::kInvalidArgument, "reversals = {} must be >= 1", reversals);
  }
  if (log_outputs_per_decade < 1) {
    return make_error(ErrorCode::kInvalidArgument, "log_outputs_per_decade = {} must be >= 1",
                      log_outputs_per_decade);
  }
  if (blocks < 2) {
    return make_error(ErrorCode::kInvalidArgument, "blocks = {} must be >= 2", blocks);
  }
  if (window_samples < 2 || window_samples > 1000) {
    return make_error(ErrorCode::kInvalidArgument, "window_samples = {} is outside [2, 1000]",
                      window_samples);
  }
  if (!(before_fraction > 0.0 && before_fraction <= 1.0)) {
    return make_error(ErrorCode::kInvalidArgument, "before_fraction = {} is outside (0, 1]",
                      before_fraction);
  }
  if (!(after_min_strain >= 0.0 && after_max_strain > after_min_strain)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "after window [{}, {}] must satisfy 0 <= min < max", after_min_strain,
                      after_max_strain);
  }
  return Status::ok();
}

std::vector<double> trapezoid_weights(const std::vector<double>& x) {
  const std::size_t n = x.size();
  std::vector<double> w(n, 0.0);
  if (n == 1) w[0] = 1.0;
  if (n < 2) return w;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double half = 0.5 * (x[k + 1] - x[k]);
    w[k] += half;
    w[k + 1] += half;
  }
  return w;
}

double trapezoid_mean(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.empty() || x.size() != y.size()) return std::nan("");
  if (x.size() == 1 || !(x.back() > x.front())) {
    double s = 0.0;
    for (double v : y) s += v;
    return s / static_cast<double>(y.size());
  }
  const std::vector<double> w = trapezoid_weights(x);
  double s = 0.0;
  for (std::size_t k = 0; k < x.size(); ++k) s += w[k] * y[k];
  return s / (x.back() - x.front());
}

namespace {

struct Runner {
  Simulation& sim;
  const ProtocolParams& protocol;
  const RunControl& control;
  RunResult& result;
  double planned_strain = 1.0;
  int segment = 0;
  const ProtocolCheckpoint* resume = nullptr;  ///< where a continued run picks up, or null
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  double cpu_start = 0.0;
  double wall_before = 0.0, cpu_before = 0.0;  ///< spent by earlier attempts [s]

  /// The checkpoint of the run standing at `travelled`/`next` in the current segment.
  ProtocolCheckpoint checkpoint(double travelled, std::size_t next, double overlap_average,
                                double last_adjusted, bool complete) const {
    ProtocolCheckpoint c;
    c.state = sim.state();
    c.diagnostics = sim.diagnostics();
    c.normal_stiffness = sim.params().normal_stiffness;
    c.samples = result.samples;
    c.steady = result.steady;
    c.warnings = result.warnings;
    c.segment = segment;
    c.segment_strain = travelled;
    c.next_output = next;
    c.overlap_average = overlap_average;
    c.last_adjusted = last_adjusted;
    c.strain_travelled = result.strain_travelled;
    c.planned_strain = planned_strain;
    c.wall_seconds = wall_before + wall_elapsed();
    c.cpu_seconds = cpu_before + thread_cpu_seconds() - cpu_start;
    c.complete = complete;
    return c;
  }
  [[nodiscard]] double wall_elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  /// Hands a checkpoint to the control (timing it).
  Status save(double travelled, std::size_t next, double overlap_average, double last_adjusted,
              bool complete) {
    if (!control.checkpoint) return Status::ok();
    const auto t0 = std::chrono::steady_clock::now();
    Status s =
        control.checkpoint(checkpoint(travelled, next, overlap_average, last_adjusted, complete));
    result.checkpoint_seconds +=
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++result.checkpoints;
    return s;
  }

  /// Shears |strain_length| at `rate`, measuring at every strain in `outputs` (measured from
  /// the start of the segment, ascending, within (0, length]); 0 is measured too when listed.
  /// `adjust_stiffness`: the segment is a pre-shear in which overlap_target adjusts kn.
  /// A continued run skips the segments its checkpoint had finished and enters the one in
  /// progress where the checkpoint stood.
  Status run_segment(double rate, double length, const std::vector<double>& outputs, int leg,
                     bool steady_after, double steady_from, bool adjust_stiffness = false) {
    double travelled = 0.0;
    std::size_t next = 0;
    double overlap_average = -1.0;  // of the samples' largest overlaps, over kMemory strain
    double last_adjusted = 0.0;
    if (resume != nullptr) {
      if (segment < resume->segment) {  // finished before the checkpoint
        ++segment;
        return Status::ok();
      }
      travelled = resume->segment_strain;
      next = resume->next_output;
      overlap_average = resume->overlap_average;
      last_adjusted = resume->last_adjusted;
      resume = nullptr;
    }
    auto adjust = [&](const StressSample& s) {
      // LF_DEM's scheme (System::adjustContactModelParameters): overlap ~ 1/kn, so the target
      // stiffness is kn * overlap / target; kn relaxes towards it over kRelax strain. Each
      // change is bounded to a factor 2 (one output's extreme overlap is noisy).
      constexpr double kMemory = 0.1;
      constexpr double kRelax = 0.2;
      const double target = sim.params().overlap_target;
      const double step = travelled - last_adjusted;
      last_adjusted = travelled;
      overlap_average =
          overlap_average < 0.0
              ? s.max_overlap
              : overlap_average + (s.max_overlap - overlap_average) * std::min(1.0, step / kMemory);
      if (!(overlap_average > 0.0) || !(step > 0.0)) return;
      const double factor =
          std::clamp(std::pow(overlap_average / target, std::min(1.0, step / kRelax)), 0.5, 2.0);
      sim.set_normal_stiffness(std::clamp(sim.params().normal_stiffness * factor, 1e2, 1e9));
    };
    auto record = [&](const StressSample& s) {
      if (adjust_stiffness) adjust(s);
      RunSample row;
      row.stress = s;
      row.segment = segment;
      row.leg = leg;
      row.segment_strain = travelled;
      row.steady = steady_after && travelled >= steady_from - 1e-12;
      result.samples.push_back(row);
      if (control.progress) {
        control.progress(Progress{
            .fraction = std::min(1.0, (result.strain_travelled + travelled) / planned_strain),
            .strain_travelled = result.strain_travelled + travelled,
            .steps = sim.diagnostics().steps,
            .eta_r = s.eta_r,
            .shear_rate = rate});
      }
    };
    constexpr double kTol = 1e-10;
    while (travelled < length - kTol) {
      // Between two steps the run is fully described by (state, samples, travelled, next):
      // the place to checkpoint and to stop.
      if (control.stop_requested && control.stop_requested()) {
        SHEARREV_RETURN_IF_ERROR(save(travelled, next, overlap_average, last_adjusted, false));
        return make_error(ErrorCode::kCancelled,
                          "stopped on request at {:.1f} % of the planned strain",
                          100.0 * (result.strain_travelled + travelled) / planned_strain);
      }
      if (control.checkpoint_due && control.checkpoint_due()) {
        SHEARREV_RETURN_IF_ERROR(save(travelled, next, overlap_average, last_adjusted, false));
      }
      while (next < outputs.size() && outputs[next] < travelled - kTol) ++next;
      const bool measure_now = next < outputs.size() && std::abs(outputs[next] - travelled) <= kTol;
      if (measure_now) ++next;
      const double target = next < outputs.size() ? std::min(outputs[next], length) : length;
      const double before = sim.box().strain();
      StressSample sample;
      SHEARREV_RETURN_IF_ERROR(
          sim.step(rate, std::max(target - travelled, 1e-14), measure_now ? &sample : nullptr));
      if (measure_now) record(sample);
      travelled += std::abs(sim.box().strain() - before);
      if (std::abs(travelled - target) <= kTol) travelled = target;
    }
    if (!outputs.empty() && std::abs(outputs.back() - length) <= kTol && next < outputs.size()) {
      SHEARREV_ASSIGN_OR_RETURN(const StressSample s, sim.measure(rate));
      record(s);
    }
    result.strain_travelled += length;
    ++segment;
    return Status::ok();
  }
};

std::vector<double> regular_outputs(double length, double interval) {
  std::vector<double> out;
  const auto count = static_cast<long>(std::floor(length / interval + 1e-9));
  for (long k = 1; k <= count; ++k) out.push_back(static_cast<double>(k) * interval);
  if (out.empty() || out.back() < length - 1e-9) out.push_back(length);
  return out;
}

/// Uniform outputs over [lo, hi] (both ends) at a spacing of at most min(interval,
/// (hi - lo)/samples), in place of the outputs already inside (lo, hi): a window is sampled
/// uniformly, so a mean over its samples and a mean over its strain agree (to the half weights
/// of its two ends) whichever rule a reader applies.
void add_window(std::vector<double>& out, double lo, double hi, double interval, int samples) {
  if (!(hi > lo)) return;
  out.erase(std::remove_if(out.begin(), out.end(),
                           [&](double g) { return g > lo + 1e-9 && g < hi - 1e-9; }),
            out.end());
  const double spacing = std::min(interval, (hi - lo) / samples);
  const auto count = static_cast<long>(std::ceil((hi - lo) / spacing - 1e-9));
  for (long k = 0; k <= count; ++k) {
    out.push_back(lo + (hi - lo) * static_cast<double>(k) / static_cast<double>(count));
  }
}

}  // namespace

std::vector<double> leg_outputs(double length, const ProtocolParams& p, bool after_reversal) {
  std::vector<double> out = regular_outputs(length, p.output_interval);
  if (after_reversal) {
    for (int k = 0;; ++k) {
      const double g =
          p.first_log_strain * std::pow(10.0, static_cast<double>(k) / p.log_outputs_per_decade);
      if (g >= length) break;
      out.push_back(g);
    }
    add_window(out, p.after_min_strain, std::min(p.after_max_strain, length), p.output_interval,
               p.window_samples);
  }
  add_window(out, (1.0 - p.before_fraction) * length, length, p.output_interval, p.window_samples);
  std::sort(out.begin(), out.end());
  std::vector<double> unique;
  for (double g : out) {
    if (g <= 1e-12 || g > length + 1e-9) continue;
    if (unique.empty() || g - unique.back() > 1e-9) unique.push_back(std::min(g, length));
  }
  return unique;
}

namespace {

/// Strain weights of the selected rows: trapezoidal in segment_strain within each contiguous
/// run (same leg and segment, strain ascending), so every run's samples stand for the strain
/// they span.
std::vector<double> strain_weights(const std::vector<const RunSample*>& rows) {
  std::vector<double> w;
  w.reserve(rows.size());
  std::size_t k = 0;
  while (k < rows.size()) {
    std::size_t e = k + 1;
    while (e < rows.size() && rows[e]->leg == rows[k]->leg &&
           rows[e]->segment == rows[k]->segment &&
           rows[e]->segment_strain > rows[e - 1]->segment_strain) {
      ++e;
    }
    std::vector<double> x;
    for (std::size_t q = k; q < e; ++q) x.push_back(rows[q]->segment_strain);
    std::vector<double> t = trapezoid_weights(x);
    if (e - k == 1) t[0] = 0.0;  // an isolated sample spans no strain of its own ...
    w.insert(w.end(), t.begin(), t.end());
    k = e;
  }
  double total = 0.0;
  for (double v : w) total += v;
  if (!(total > 0.0)) std::fill(w.begin(), w.end(), 1.0);  // ... unless all are isolated
  return w;
}

SteadyStateResult summarise_steady(const std::vector<RunSample>& samples, int segment, double rate,
                                   int blocks) {
  SteadyStateResult r;
  r.shear_rate = rate;
  std::vector<const RunSample*> rows;
  for (const auto& row : samples) {
    if (row.segment == segment && row.steady) rows.push_back(&row);
  }
  r.samples = static_cast<int>(rows.size());
  if (rows.empty()) return r;
  const std::vector<double> w = strain_weights(rows);
  double total = 0.0;
  for (double v : w) total += v;
  auto mean_of = [&](auto field) {
    double s = 0.0;
    for (std::size_t k = 0; k < rows.size(); ++k) s += w[k] * field(rows[k]->stress);
    return s / total;
  };
  auto block_of = [&](auto field) {
    std::vector<double> v;
    v.reserve(rows.size());
    for (const RunSample* row : rows) v.push_back(field(row->stress));
    return signal::weighted_fixed_block_average(v, w, static_cast<std::size_t>(blocks));
  };
  const signal::BlockAverage b = block_of([](const StressSample& s) { return s.eta_r; });
  r.eta_r = b.mean;
  r.eta_r_stderr = b.standard_error;
  r.eta_hydro_stderr = block_of([](const StressSample& s) { return s.eta_hydro; }).standard_error;
  r.eta_contact_stderr =
      block_of([](const StressSample& s) { return s.eta_contact; }).standard_error;
  r.stress_reduced = mean_of([](const StressSample& s) { return std::abs(s.stress_reduced); });
  r.eta_hydro = mean_of([](const StressSample& s) { return s.eta_hydro; });
  r.eta_contact = mean_of([](const StressSample& s) { return s.eta_contact; });
  r.eta_repulsion = mean_of([](const StressSample& s) { return s.eta_repulsion; });
  r.eta_hydro_source = mean_of([](const StressSample& s) { return s.eta_hydro_source; });
  r.eta_contact_source = mean_of([](const StressSample& s) { return s.eta_contact_source; });
  r.eta_repulsion_source = mean_of([](const StressSample& s) { return s.eta_repulsion_source; });
  r.eta_contact_dashpot = mean_of([](const StressSample& s) { return s.eta_contact_dashpot; });
  r.n1 = mean_of([](const StressSample& s) { return s.n1; });
  r.n2 = mean_of([](const StressSample& s) { return s.n2; });
  r.particle_pressure = mean_of([](const StressSample& s) { return s.particle_pressure; });
  r.contact_number = mean_of([](const StressSample& s) { return s.contact_number; });
  r.frictional_contact_number =
      mean_of([](const StressSample& s) { return s.frictional_contact_number; });
  r.mean_overlap = mean_of([](const StressSample& s) { return s.mean_overlap; });
  for (const RunSample* row : rows) {
    r.max_overlap = std::max(r.max_overlap, row->stress.max_overlap);
  }
  return r;
}

}  // namespace

ReversalDirect summarise_reversals(const std::vector<RunSample>& samples, int reversals,
                                   const ProtocolParams& p) {
  // Per reversal: the strain-trapezoid mean of every part over the window before it (the end
  // of leg k - 1) and after it (leg k), in three groupings.
  struct Parts {
    double hydro = 0, contact = 0, repulsion = 0;                       // by type
    double hydro_source = 0, contact_source = 0, repulsion_source = 0;  // by source
    double dashpot = 0, total = 0;
  };
  auto window_mean = [&](int leg, double lo, double hi) -> std::optional<Parts> {
    std::vector<double> x;
    std::vector<std::vector<double>> y(8);
    for (const auto& row : samples) {
      if (row.leg != leg || row.segment_strain < lo - 1e-9 || row.segment_strain > hi + 1e-9) {
        continue;
      }
      const StressSample& st = row.stress;
      x.push_back(row.segment_strain);
      const double v[8] = {st.eta_hydro,           st.eta_contact,
                           st.eta_repulsion,       st.eta_hydro_source,
                           st.eta_contact_source,  st.eta_repulsion_source,
                           st.eta_contact_dashpot, st.eta_r};
      for (int c = 0; c < 8; ++c) y[c].push_back(v[c]);
    }
    if (x.empty()) return std::nullopt;
    double m[8];
    for (int c = 0; c < 8; ++c) m[c] = trapezoid_mean(x, y[c]);
    return Parts{m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]};
  };
  std::vector<Parts> before;
  std::vector<Parts> after;
  for (int k = 1; k <= reversals; ++k) {
    auto b = window_mean(k - 1, (1.0 - p.before_fraction) * p.strain, p.strain);
    auto a = window_mean(k, p.after_min_strain, p.after_max_strain);
    if (!b || !a) continue;
    before.push_back(*b);
    after.push_back(*a);
  }
  auto mean = [](const std::vector<double>& v) {
    double s = 0.0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  };
  auto sem = [&](const std::vector<double>& v) {
    if (v.size() < 2) return 0.0;
    const double m = mean(v);
    double var = 0.0;
    for (double x : v) var += (x - m) * (x - m);
    return std::sqrt(var / static_cast<double>(v.size() - 1) / static_cast<double>(v.size()));
  };
  // One grouping from per-reversal accessors of (hydro, contact, repulsion).
  auto grouping = [&](auto hydro, auto contact, auto repulsion, bool with_dashpot) {
    std::vector<double> hb, cb, rb, ha, ca, ra, db, da, tb;
    for (std::size_t k = 0; k < before.size(); ++k) {
      hb.push_back(hydro(before[k])), cb.push_back(contact(before[k]));
      rb.push_back(repulsion(before[k]));
      ha.push_back(hydro(after[k])), ca.push_back(contact(after[k]));
      ra.push_back(repulsion(after[k]));
      db.push_back(with_dashpot ? before[k].dashpot : 0.0);
      da.push_back(with_dashpot ? after[k].dashpot : 0.0);
      tb.push_back(before[k].total);
    }
    ReversalComponents c;
    c.hydro_before = mean(hb), c.contact_before = mean(cb), c.repulsion_before = mean(rb);
    c.hydro_after = mean(ha), c.contact_after = mean(ca), c.repulsion_after = mean(ra);
    c.hydro_after_stderr = sem(ha), c.contact_before_stderr = sem(cb);
    c.contact_dashpot_before = mean(db), c.contact_dashpot_after = mean(da);
    c.total_before = mean(tb), c.total_before_stderr = sem(tb);
    return c;
  };
  ReversalDirect d;
  d.reversals = reversals;
  d.by_type =
      grouping([](const Parts& q) { return q.hydro; }, [](const Parts& q) { return q.contact; },
               [](const Parts& q) { return q.repulsion; }, true);
  d.by_type_all_lubrication = d.by_type;
  d.by_type_dashpots_as_contact = grouping([](const Parts& q) { return q.hydro - q.dashpot; },
                                           [](const Parts& q) { return q.contact + q.dashpot; },
                                           [](const Parts& q) { return q.repulsion; }, true);
  d.by_source = grouping([](const Parts& q) { return q.hydro_source; },
                         [](const Parts& q) { return q.contact_source; },
                         [](const Parts& q) { return q.repulsion_source; }, false);
  return d;
}

std::string packing_warning(const SimulationParams& params, const PackingDiagnostics& packing) {
  return fmt::format(
      "the random packing at phi = {} did not relax: after {} sweeps its largest overlap is "
      "{:.3g} abar (target < {:.3g}); the contact springs push the overlaps apart in the first "
      "steps, so leave equilibration_strain long enough, or start from a relaxed restart.h5",
      params.volume_fraction, packing.sweeps, packing.max_overlap, kPackingOverlap);
}

std::string RunResult::brief_report() const {
  std::string out =
      fmt::format("{} steps over strain {:.4g} in {:.1f} s ({} list rebuilds)", diagnostics.steps,
                  strain_travelled, wall_seconds, diagnostics.list_rebuilds);
  for (const auto& s : steady) {
    out += fmt::format(
        "; rate {:.4g}: eta_r = {:.4g} +- {:.2g} (hydro {:.3g}, contact {:.3g}, "
        "repulsion {:.3g}), Z = {:.3g}, Z_f = {:.3g}, max overlap {:.3g}",
        s.shear_rate, s.eta_r, s.eta_r_stderr, s.eta_hydro, s.eta_contact, s.eta_repulsion,
        s.contact_number, s.frictional_contact_number, s.max_overlap);
  }
  return out;
}

Expected<double> mean_viscosity_over(Simulation& sim, double shear_rate, double strain,
                                     double interval) {
  if (!(strain > 0.0) || !(interval > 0.0)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "mean_viscosity_over: strain ({}) and interval ({}) must be > 0", strain,
                      interval);
  }
  const double start = sim.box().strain();
  double sum = 0.0;
  int count = 0;
  double next_out = 0.0;
  while (true) {
    const double done = std::abs(sim.box().strain() - start);
    if (done >= strain - 1e-12) break;
    const bool out = done >= next_out - 1e-12;
    if (out) next_out += interval;
    StressSample s;
    SHEARREV_RETURN_IF_ERROR(
        sim.step(shear_rate, std::min(next_out, strain) - done, out ? &s : nullptr));
    if (out) {
      sum += s.eta_r;
      ++count;
    }
  }
  return sum / count;
}

double ProtocolCheckpoint::fraction() const {
  if (complete) return 1.0;
  if (!(planned_strain > 0.0)) return 0.0;
  return std::clamp((strain_travelled + segment_strain) / planned_strain, 0.0, 1.0);
}

Expected<RunResult> run_protocol(const SimulationParams& params, const ProtocolParams& protocol,
                                 std::optional<SimulationState> initial,
                                 const ProgressCallback& progress) {
  return run_protocol(params, protocol, std::move(initial), RunControl{.progress = progress},
                      nullptr);
}

Expected<RunResult> run_protocol(const SimulationParams& params, const ProtocolParams& protocol,
                                 std::optional<SimulationState> initial, const RunControl& control,
                                 const ProtocolCheckpoint* resume) {
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = thread_cpu_seconds();
  SHEARREV_RETURN_IF_ERROR(params.validate());
  SHEARREV_RETURN_IF_ERROR(protocol.validate());
  SimulationState state;
  PackingDiagnostics packing{.relaxed = true};
  SimulationParams start_params = params;
  if (resume != nullptr) {
    if (!(resume->normal_stiffness > 0.0)) {
      return make_error(ErrorCode::kInvalidArgument, "checkpoint: normal stiffness {} must be > 0",
                        resume->normal_stiffness);
    }
    state = resume->state;
    start_params.normal_stiffness = resume->normal_stiffness;  // where overlap_target left it
  } else if (initial.has_value()) {
    state = std::move(*initial);
  } else {
    SHEARREV_ASSIGN_OR_RETURN(state, make_random_packing(params, &packing));
  }
  SHEARREV_ASSIGN_OR_RETURN(Simulation sim, Simulation::create(start_params, std::move(state)));
  RunResult result;
  Runner runner{sim, protocol, control, result};
  runner.start = t0;
  runner.cpu_start = c0;
  const std::vector<double> rates = protocol.protocol == Protocol::kSweep
                                        ? protocol.shear_rates
                                        : std::vector<double>{protocol.shear_rate};
  const bool adjusting = params.overlap_target > 0.0;
  if (resume != nullptr) {
    sim.restore_diagnostics(resume->diagnostics);
    result.samples = resume->samples;
    result.steady = resume->steady;
    result.warnings = resume->warnings;  // the start's warnings below are among them
    result.strain_travelled = resume->strain_travelled;
    result.resumed = true;
    result.resumed_from_fraction = resume->fraction();
    runner.resume = resume;
    runner.wall_before = resume->wall_seconds;
    runner.cpu_before = resume->cpu_seconds;
  } else {
    if (!packing.relaxed) result.warnings.push_back(packing_warning(params, packing));
    if (adjusting && !(protocol.equilibration_strain > 0.0)) {
      result.warnings.push_back(fmt::format(
          "overlap_target = {} adjusts kn only during the pre-shear, and equilibration_strain is "
          "0: kn stays {}",
          params.overlap_target, params.normal_stiffness));
    }
  }
  switch (protocol.protocol) {
    case Protocol::kSteady:
    case Protocol::kSweep: {
      runner.planned_strain =
          static_cast<double>(rates.size()) * (protocol.equilibration_strain + protocol.strain);
      for (std::size_t k = 0; k < rates.size(); ++k) {
        const double rate = rates[k];
        if (protocol.equilibration_strain > 0.0) {
          SHEARREV_RETURN_IF_ERROR(runner.run_segment(
              rate, protocol.equilibration_strain,
              regular_outputs(protocol.equilibration_strain, protocol.output_interval), -1, false,
              0.0, adjusting));
        }
        SHEARREV_RETURN_IF_ERROR(runner.run_segment(
            rate, protocol.strain, regular_outputs(protocol.strain, protocol.output_interval), -1,
            true, 0.0));
        if (result.steady.size() > k) continue;  // summarised before the checkpoint
        result.steady.push_back(
            summarise_steady(result.samples, runner.segment - 1, rate, protocol.blocks));
        result.steady.back().kn = sim.params().normal_stiffness;
      }
      break;
    }
    case Protocol::kReversal: {
      const double rate = protocol.shear_rate;
      runner.planned_strain =
          protocol.equilibration_strain + (protocol.reversals + 1) * protocol.strain;
      if (protocol.equilibration_strain > 0.0) {
        SHEARREV_RETURN_IF_ERROR(runner.run_segment(
            rate, protocol.equilibration_strain,
            regular_outputs(protocol.equilibration_strain, protocol.output_interval), -1, false,
            0.0, adjusting));
      }
      for (int leg = 0; leg <= protocol.reversals; ++leg) {
        const double signed_rate = leg % 2 == 0 ? rate : -rate;
        const std::vector<double> outputs = leg_outputs(protocol.strain, protocol, leg > 0);
        // Steady averages use the second half of every leg (away from the transients).
        SHEARREV_RETURN_IF_ERROR(runner.run_segment(signed_rate, protocol.strain, outputs, leg,
                                                    true, 0.5 * protocol.strain));
      }
      // One steady summary over every leg's second half, with |rate|.
      SteadyStateResult all;
      {
        std::vector<RunSample> steady_rows;
        for (auto row : result.samples) {
          if (row.leg >= 0 && row.steady) {
            row.segment = 0;
            steady_rows.push_back(row);
          }
        }
        all = summarise_steady(steady_rows, 0, rate, protocol.blocks);
        all.kn = sim.params().normal_stiffness;
      }
      result.steady.clear();
      result.steady.push_back(all);
      result.reversal = summarise_reversals(result.samples, protocol.reversals, protocol);
      break;
    }
  }
  if (runner.resume != nullptr &&
      !(runner.resume->complete && runner.resume->segment == runner.segment)) {
    return make_error(ErrorCode::kInvalidArgument,
                      "checkpoint: segment {} is beyond the protocol's {} segments (a checkpoint "
                      "of another protocol?)",
                      runner.resume->segment, runner.segment);
  }
  // The complete checkpoint: continuing it repeats only the summaries below.
  SHEARREV_RETURN_IF_ERROR(runner.save(0.0, 0, -1.0, 0.0, true));
  result.final_state = sim.state();
  result.diagnostics = sim.diagnostics();
  result.normal_stiffness = sim.params().normal_stiffness;
  // Diagnosis: contact stiffness against the stress.
  for (const auto& s : result.steady) {
    if (s.max_overlap > params.overlap_warning) {
      result.warnings.push_back(fmt::format(
          "at rate {:.4g} the largest overlap is {:.3g} abar (mean {:.3g}) > overlap_warning "
          "{:.3g}: kn = {:.4g} F/a is too soft for stress {:.4g} F/a^2; raise kn",
          s.shear_rate, s.max_overlap, s.mean_overlap, params.overlap_warning,
          sim.normal_stiffness(s.shear_rate), s.stress_reduced));
    }
  }
  for (double rate : rates) {
    const double tau = sim.contact_relaxation_time(rate);
    const double dt = params.max_displacement / rate;  // upper bound of the step [time]
    if (tau > 0.0 && dt > 0.2 * tau) {
      result.warnings.push_back(fmt::format(
          "at rate {:.4g} the step bound {:.3g} is not << the contact relaxation time {:.3g} "
          "(damping/kn, docs/physics.md §8.4); lower max_displacement or kn",
          rate, dt, tau));
    }
  }
  result.wall_seconds =
      runner.wall_before +
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.cpu_seconds = runner.cpu_before + thread_cpu_seconds() - c0;
  return result;
}

}  // namespace shearrev::sim
