#include "sim/protocol.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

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

BlockAverage block_average(const std::vector<double>& values, int blocks) {
  BlockAverage out;
  const auto n = static_cast<int>(values.size());
  if (n == 0) return out;
  double sum = 0.0;
  for (double v : values) sum += v;
  out.mean = sum / n;
  const int nb = std::min(blocks, n);
  if (nb < 2) return out;
  std::vector<double> means(static_cast<std::size_t>(nb), 0.0);
  for (int b = 0; b < nb; ++b) {
    const int lo = b * n / nb;
    const int hi = (b + 1) * n / nb;
    double s = 0.0;
    for (int k = lo; k < hi; ++k) s += values[k];
    means[b] = s / (hi - lo);
  }
  double m = 0.0;
  for (double v : means) m += v;
  m /= nb;
  double var = 0.0;
  for (double v : means) var += (v - m) * (v - m);
  var /= (nb - 1);
  out.stderr_ = std::sqrt(var / nb);
  return out;
}

namespace {

struct Runner {
  Simulation& sim;
  const ProtocolParams& protocol;
  const ProgressCallback& progress;
  RunResult& result;
  double planned_strain = 1.0;
  int segment = 0;

  /// Shears |strain_length| at `rate`, measuring at every strain in `outputs` (measured from
  /// the start of the segment, ascending, within (0, length]); 0 is measured too when listed.
  Status run_segment(double rate, double length, const std::vector<double>& outputs, int leg,
                     bool steady_after, double steady_from) {
    double travelled = 0.0;
    std::size_t next = 0;
    auto record = [&](const StressSample& s) {
      RunSample row;
      row.stress = s;
      row.segment = segment;
      row.leg = leg;
      row.segment_strain = travelled;
      row.steady = steady_after && travelled >= steady_from - 1e-12;
      result.samples.push_back(row);
      if (progress) {
        progress(Progress{
            .fraction = std::min(1.0, (result.strain_travelled + travelled) / planned_strain),
            .strain_travelled = result.strain_travelled + travelled,
            .steps = sim.diagnostics().steps,
            .eta_r = s.eta_r,
            .shear_rate = rate});
      }
    };
    constexpr double kTol = 1e-10;
    while (travelled < length - kTol) {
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

std::vector<double> reversal_outputs(double length, const ProtocolParams& p) {
  std::vector<double> out = regular_outputs(length, p.output_interval);
  for (int k = 0;; ++k) {
    const double g =
        p.first_log_strain * std::pow(10.0, static_cast<double>(k) / p.log_outputs_per_decade);
    if (g >= length) break;
    out.push_back(g);
  }
  std::sort(out.begin(), out.end());
  std::vector<double> unique;
  for (double g : out) {
    if (unique.empty() || g - unique.back() > 1e-9) unique.push_back(g);
  }
  return unique;
}

SteadyStateResult summarise_steady(const std::vector<RunSample>& samples, int segment, double rate,
                                   int blocks) {
  SteadyStateResult r;
  r.shear_rate = rate;
  std::vector<double> eta;
  auto mean_of = [&](auto field) {
    double s = 0.0;
    int n = 0;
    for (const auto& row : samples) {
      if (row.segment == segment && row.steady) {
        s += field(row.stress);
        ++n;
      }
    }
    return n > 0 ? s / n : 0.0;
  };
  for (const auto& row : samples) {
    if (row.segment == segment && row.steady) eta.push_back(row.stress.eta_r);
  }
  r.samples = static_cast<int>(eta.size());
  const BlockAverage b = block_average(eta, blocks);
  r.eta_r = b.mean;
  r.eta_r_stderr = b.stderr_;
  r.stress_reduced = mean_of([](const StressSample& s) { return std::abs(s.stress_reduced); });
  r.eta_hydro = mean_of([](const StressSample& s) { return s.eta_hydro; });
  r.eta_contact = mean_of([](const StressSample& s) { return s.eta_contact; });
  r.eta_repulsion = mean_of([](const StressSample& s) { return s.eta_repulsion; });
  r.eta_hydro_source = mean_of([](const StressSample& s) { return s.eta_hydro_source; });
  r.eta_contact_source = mean_of([](const StressSample& s) { return s.eta_contact_source; });
  r.eta_repulsion_source = mean_of([](const StressSample& s) { return s.eta_repulsion_source; });
  r.n1 = mean_of([](const StressSample& s) { return s.n1; });
  r.n2 = mean_of([](const StressSample& s) { return s.n2; });
  r.particle_pressure = mean_of([](const StressSample& s) { return s.particle_pressure; });
  r.contact_number = mean_of([](const StressSample& s) { return s.contact_number; });
  r.frictional_contact_number =
      mean_of([](const StressSample& s) { return s.frictional_contact_number; });
  r.mean_overlap = mean_of([](const StressSample& s) { return s.mean_overlap; });
  for (const auto& row : samples) {
    if (row.segment == segment && row.steady) {
      r.max_overlap = std::max(r.max_overlap, row.stress.max_overlap);
    }
  }
  return r;
}

ReversalDirect summarise_reversals(const std::vector<RunSample>& samples, int reversals,
                                   const ProtocolParams& p) {
  ReversalDirect d;
  d.reversals = reversals;
  std::vector<double> hb, cb, rb, ha, ca, ra, hbs, cbs, rbs, has, cas, ras, db, da;
  for (int k = 1; k <= reversals; ++k) {
    double s[14] = {};
    int nb = 0;
    int na = 0;
    for (const auto& row : samples) {
      const StressSample& st = row.stress;
      if (row.leg == k - 1 && row.segment_strain >= (1.0 - p.before_fraction) * p.strain - 1e-9) {
        s[0] += st.eta_hydro, s[1] += st.eta_contact, s[2] += st.eta_repulsion;
        s[3] += st.eta_hydro_source, s[4] += st.eta_contact_source;
        s[5] += st.eta_repulsion_source;
        s[12] += st.eta_contact_dashpot;
        ++nb;
      }
      if (row.leg == k && row.segment_strain >= p.after_min_strain - 1e-12 &&
          row.segment_strain <= p.after_max_strain + 1e-12) {
        s[6] += st.eta_hydro, s[7] += st.eta_contact, s[8] += st.eta_repulsion;
        s[9] += st.eta_hydro_source, s[10] += st.eta_contact_source;
        s[11] += st.eta_repulsion_source;
        s[13] += st.eta_contact_dashpot;
        ++na;
      }
    }
    if (nb == 0 || na == 0) continue;
    hb.push_back(s[0] / nb), cb.push_back(s[1] / nb), rb.push_back(s[2] / nb);
    hbs.push_back(s[3] / nb), cbs.push_back(s[4] / nb), rbs.push_back(s[5] / nb);
    ha.push_back(s[6] / na), ca.push_back(s[7] / na), ra.push_back(s[8] / na);
    has.push_back(s[9] / na), cas.push_back(s[10] / na), ras.push_back(s[11] / na);
    db.push_back(s[12] / nb), da.push_back(s[13] / na);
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
  d.by_type = {mean(hb), mean(cb), mean(rb), mean(ha), mean(ca),
               mean(ra), sem(ha),  sem(cb),  mean(db), mean(da)};
  d.by_source = {mean(hbs), mean(cbs), mean(rbs), mean(has),
                 mean(cas), mean(ras), sem(has),  sem(cbs)};
  std::vector<double> hbl = hb, cbl = cb, hal = ha, cal = ca;
  for (std::size_t k = 0; k < hb.size(); ++k) {
    hbl[k] += db[k], cbl[k] -= db[k], hal[k] += da[k], cal[k] -= da[k];
  }
  d.by_type_all_lubrication = {mean(hbl), mean(cbl), mean(rb), mean(hal),
                               mean(cal), mean(ra),  sem(hal), sem(cbl)};
  return d;
}

}  // namespace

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

Expected<RunResult> run_protocol(const SimulationParams& params, const ProtocolParams& protocol,
                                 std::optional<SimulationState> initial,
                                 const ProgressCallback& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  timespec c0{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0);
  SHEARREV_RETURN_IF_ERROR(params.validate());
  SHEARREV_RETURN_IF_ERROR(protocol.validate());
  SimulationState state;
  if (initial.has_value()) {
    state = std::move(*initial);
  } else {
    SHEARREV_ASSIGN_OR_RETURN(state, make_random_packing(params));
  }
  SHEARREV_ASSIGN_OR_RETURN(Simulation sim, Simulation::create(params, std::move(state)));
  RunResult result;
  Runner runner{sim, protocol, progress, result};
  const std::vector<double> rates = protocol.protocol == Protocol::kSweep
                                        ? protocol.shear_rates
                                        : std::vector<double>{protocol.shear_rate};
  switch (protocol.protocol) {
    case Protocol::kSteady:
    case Protocol::kSweep: {
      runner.planned_strain =
          static_cast<double>(rates.size()) * (protocol.equilibration_strain + protocol.strain);
      for (double rate : rates) {
        if (protocol.equilibration_strain > 0.0) {
          SHEARREV_RETURN_IF_ERROR(runner.run_segment(
              rate, protocol.equilibration_strain,
              regular_outputs(protocol.equilibration_strain, protocol.output_interval), -1, false,
              0.0));
        }
        SHEARREV_RETURN_IF_ERROR(runner.run_segment(
            rate, protocol.strain, regular_outputs(protocol.strain, protocol.output_interval), -1,
            true, 0.0));
        result.steady.push_back(
            summarise_steady(result.samples, runner.segment - 1, rate, protocol.blocks));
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
            0.0));
      }
      for (int leg = 0; leg <= protocol.reversals; ++leg) {
        const double signed_rate = leg % 2 == 0 ? rate : -rate;
        const std::vector<double> outputs =
            leg == 0 ? regular_outputs(protocol.strain, protocol.output_interval)
                     : reversal_outputs(protocol.strain, protocol);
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
      }
      result.steady.push_back(all);
      result.reversal = summarise_reversals(result.samples, protocol.reversals, protocol);
      break;
    }
  }
  result.final_state = sim.state();
  result.diagnostics = sim.diagnostics();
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
          "(damping/kn, physics.md §8.4); lower max_displacement or kn",
          rate, dt, tau));
    }
  }
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  timespec c1{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
  result.cpu_seconds = static_cast<double>(c1.tv_sec - c0.tv_sec) +
                       1e-9 * static_cast<double>(c1.tv_nsec - c0.tv_nsec);
  return result;
}

}  // namespace shearrev::sim
