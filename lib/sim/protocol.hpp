#pragma once
/// Shear protocols on top of Simulation: steady shear, shear reversal (triangle strain), rate
/// sweep (flow curve). Pure computation: no files, no printing; progress goes to a callback.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.hpp"
#include "sim/simulation.hpp"

namespace shearrev::sim {

enum class Protocol { kSteady, kReversal, kSweep };
[[nodiscard]] std::string_view to_string(Protocol protocol);
[[nodiscard]] Expected<Protocol> parse_protocol(std::string_view text);

struct ProtocolParams {
  Protocol protocol = Protocol::kSteady;
  double shear_rate = 0.74;           ///< imposed rate [gammadot0] (steady, reversal), > 0
  std::vector<double> shear_rates;    ///< sweep rates [gammadot0], each > 0 (sweep only)
  double strain = 10.0;               ///< strain per steady run, or per reversal leg, > 0
  int reversals = 4;                  ///< number of reversals (reversal protocol), >= 1
  double equilibration_strain = 5.0;  ///< strain sheared before averaging/first leg, >= 0
  double output_interval = 0.05;      ///< strain between regular outputs, > 0
  double first_log_strain = 1.0e-4;   ///< first log-spaced output after a reversal [strain]
  int log_outputs_per_decade = 10;    ///< log-spaced outputs per decade after a reversal, >= 1
  int blocks = 10;                    ///< blocks for block-averaged standard errors, >= 2
  double before_fraction = 0.1;       ///< "before" window = last fraction of the leg, (0, 1]
  double after_min_strain = 0.01;     ///< "after" window lower bound [strain]
  double after_max_strain = 0.2;      ///< "after" window upper bound [strain]
  /// Reversal protocol: outputs in each averaging window at least (the "after" window and the
  /// "before" window, the last before_fraction of every leg), in [2, 1000]. Those windows are
  /// sampled uniformly (only) at min(output_interval, window / window_samples); elsewhere the
  /// outputs are the log-spaced ones after a reversal and the regular ones. So every window
  /// holds enough samples for block averaging (the read-off's and the direct means') whatever
  /// the leg length and output interval, and its sample mean is its strain mean. 32 = two
  /// levels of the read-off's 16-block averaging.
  int window_samples = 32;

  [[nodiscard]] Status validate() const;
};

/// One output row.
struct RunSample {
  StressSample stress;
  int segment = 0;              ///< index of the constant-rate segment
  int leg = -1;                 ///< reversal leg (0 = before the first reversal), -1 otherwise
  double segment_strain = 0.0;  ///< |strain| since the segment (leg) began
  bool steady = false;          ///< counts towards steady averages
};

/// Block-averaged steady state at one rate. Means are over strain (trapezoidal in the strain
/// of each contiguous run of samples), so non-uniform outputs are weighted by the strain they
/// span, as the read-off weights a trace.
struct SteadyStateResult {
  double shear_rate = 0.0;      ///< [gammadot0]
  double stress_reduced = 0.0;  ///< sigma_xz a^2/F
  double eta_r = 0.0;
  double eta_r_stderr = 0.0;  ///< block-averaging standard error
  double eta_hydro = 0.0, eta_contact = 0.0, eta_repulsion = 0.0;  ///< by force type
  double eta_hydro_stderr = 0.0, eta_contact_stderr = 0.0;  ///< block-averaging standard errors
  double eta_hydro_source = 0.0, eta_contact_source = 0.0, eta_repulsion_source = 0.0;
  double n1 = 0.0, n2 = 0.0, particle_pressure = 0.0;
  double contact_number = 0.0, frictional_contact_number = 0.0;
  double max_overlap = 0.0, mean_overlap = 0.0;
  double eta_contact_dashpot = 0.0;  ///< the dashpots' part of eta_hydro (StressSample)
  double kn = 0.0;  ///< the normal stiffness of this measurement (SimulationParams units)
  int samples = 0;
};

/// Components measured directly around the reversals, relative viscosities averaged over all
/// reversals. "Before" = the mean over the last before_fraction of the leg before a reversal,
/// "after" = the mean over after_min_strain <= gamma <= after_max_strain after it; both are
/// means over strain (trapezoidal in gamma over the window's samples), not over samples, the
/// rule of the read-off (issue 11 item 7), so log-spaced outputs do not over-weight the start.
struct ReversalComponents {
  double hydro_before = 0.0, contact_before = 0.0, repulsion_before = 0.0;
  double hydro_after = 0.0, contact_after = 0.0, repulsion_after = 0.0;
  double hydro_after_stderr = 0.0, contact_before_stderr = 0.0;  ///< over reversals
  /// The dashpot (lubrication at h = 0) part of the touching pairs
  /// (StressSample::eta_contact_dashpot): inside hydro_* by type, inside contact_* in
  /// by_type_dashpots_as_contact; 0 in the by-source grouping.
  double contact_dashpot_before = 0.0, contact_dashpot_after = 0.0;
  double total_before = 0.0, total_before_stderr = 0.0;  ///< eta_r before, over reversals
};
struct ReversalDirect {
  /// By force type: hydrodynamic = every rate-proportional resistance (lubrication of every
  /// pair, the dashpots of touching pairs included, one-body drag, solvent), contact = the
  /// springs (normal and tangential), repulsion on its own — the read-off's, the seed's and
  /// LF_DEM's accounting.
  ReversalComponents by_type;
  ReversalComponents by_source;
  /// The same as by_type (kept: summaries before issue 13 named this grouping so).
  ReversalComponents by_type_all_lubrication;
  /// By type with the dashpots of touching pairs counted as contact (the default before
  /// issue 13).
  ReversalComponents by_type_dashpots_as_contact;
  int reversals = 0;
};

struct RunResult {
  std::vector<RunSample> samples;
  std::vector<SteadyStateResult> steady;
  std::optional<ReversalDirect> reversal;
  SimulationState final_state;
  SimulationDiagnostics diagnostics;
  std::vector<std::string> warnings;
  double normal_stiffness = 0.0;  ///< kn at the end (overlap_target adjusts it in the pre-shear)
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;  ///< CPU seconds of the run's thread (meaningful on a loaded machine)
  double strain_travelled = 0.0;
  bool resumed = false;                ///< continued from a ProtocolCheckpoint
  double resumed_from_fraction = 0.0;  ///< of the planned strain done when it was continued
  int checkpoints = 0;              ///< checkpoints handed to RunControl::checkpoint (this attempt)
  double checkpoint_seconds = 0.0;  ///< wall time spent in RunControl::checkpoint [s]
  [[nodiscard]] std::string brief_report() const;
};

struct Progress {
  double fraction = 0.0;  ///< of the planned strain, [0, 1]
  double strain_travelled = 0.0;
  std::uint64_t steps = 0;
  double eta_r = 0.0;  ///< last measured
  double shear_rate = 0.0;
};
using ProgressCallback = std::function<void(const Progress&)>;

/// Trapezoid weights of samples at ascending abscissae x (the strain each one stands for):
/// (x[k+1] - x[k-1])/2 inside, half the neighbouring interval at the ends; one sample gets 1.
[[nodiscard]] std::vector<double> trapezoid_weights(const std::vector<double>& x);
/// Mean over x of the samples y(x) (ascending x), trapezoidal: sum of weights * y / (x_back -
/// x_front); the single value for one sample; NaN for none.
[[nodiscard]] double trapezoid_mean(const std::vector<double>& x, const std::vector<double>& y);

/// The output strains of one reversal leg of `length` (after a reversal when `after_reversal`,
/// else the leg from the pre-sheared state): the regular outputs at output_interval and the
/// log-spaced ones after a reversal, except inside the averaging windows, which are sampled
/// uniformly at min(output_interval, window / window_samples) with both ends included.
/// Ascending, within (0, length], length included.
[[nodiscard]] std::vector<double> leg_outputs(double length, const ProtocolParams& protocol,
                                              bool after_reversal);

/// The direct components around `reversals` reversals from a reversal run's samples
/// (RunSample::leg, segment_strain) — what run_protocol reports as RunResult::reversal.
[[nodiscard]] ReversalDirect summarise_reversals(const std::vector<RunSample>& samples,
                                                 int reversals, const ProtocolParams& protocol);

/// Continues `sim` at `shear_rate` for `strain` (> 0) of strain and returns the mean eta_r of
/// the stress sampled every `interval` (the first sample at the start; each one the stress at
/// the start of the step that begins at that output strain). For paired comparisons of runs
/// started from one state (bench_sim_study paired, the step-halving test).
[[nodiscard]] Expected<double> mean_viscosity_over(Simulation& sim, double shear_rate,
                                                   double strain, double interval);

/// The warning for a random packing that did not relax (make_random_packing, phi >= 0.6).
[[nodiscard]] std::string packing_warning(const SimulationParams& params,
                                          const PackingDiagnostics& packing);

/// Where a run stands between two steps: everything run_protocol needs to continue it so that
/// the continued run ends with the uninterrupted run's results bit for bit (the state continues
/// exactly, see SimulationState; the samples so far are kept, not recomputed). Written by the
/// apps as restart.h5 (lib/results/sim_checkpoint.hpp).
struct ProtocolCheckpoint {
  SimulationState state;              ///< the configuration now
  SimulationDiagnostics diagnostics;  ///< the counters so far (steps, rebuilds, CPU per phase)
  double normal_stiffness = 0.0;      ///< kn now [SimulationParams units] (overlap_target moves it)
  std::vector<RunSample> samples;     ///< every output so far
  std::vector<SteadyStateResult> steady;  ///< the steady summaries of the finished rates
  std::vector<std::string> warnings;      ///< the run's warnings so far
  int segment = 0;              ///< the constant-rate segment in progress (earlier ones are done)
  double segment_strain = 0.0;  ///< |strain| travelled in it
  std::size_t next_output = 0;  ///< index of its next output strain (leg_outputs / regular)
  double overlap_average =
      -1.0;                    ///< overlap_target's running mean of the largest overlap (<0: none)
  double last_adjusted = 0.0;  ///< segment strain of its last kn adjustment
  double strain_travelled = 0.0;  ///< |strain| of the finished segments
  double planned_strain = 0.0;    ///< |strain| of the whole protocol
  double wall_seconds = 0.0;      ///< wall time spent so far, over every earlier attempt [s]
  double cpu_seconds = 0.0;       ///< thread CPU time spent so far [s]
  bool complete = false;          ///< every segment is done (the checkpoint at the end)
  /// Fraction of the planned strain done, [0, 1].
  [[nodiscard]] double fraction() const;
};

/// How a caller steers a long run between steps. Every member may be empty.
struct RunControl {
  ProgressCallback progress;
  /// Polled between steps: true takes a checkpoint now (e.g. every N seconds of wall time).
  std::function<bool()> checkpoint_due;
  /// Receives each checkpoint (periodic, on stop, and the complete one at the end); an error
  /// stops the run with that error.
  std::function<Status(const ProtocolCheckpoint&)> checkpoint;
  /// Polled between steps: true stops the run after handing a checkpoint to `checkpoint`;
  /// run_protocol then returns an ErrorCode::kCancelled error.
  std::function<bool()> stop_requested;
};

/// Runs a protocol from `initial` (a restart) or from a fresh random packing (a packing that did
/// not relax is a warning in RunResult::warnings).
[[nodiscard]] Expected<RunResult> run_protocol(const SimulationParams& params,
                                               const ProtocolParams& protocol,
                                               std::optional<SimulationState> initial = {},
                                               const ProgressCallback& progress = {});

/// The same, steered by `control` (checkpoints, stop requests), and continued from `resume`
/// when given (a ProtocolCheckpoint of the same params and protocol; `initial` is then
/// ignored). The result equals the uninterrupted run's (RunResult::wall_seconds and
/// cpu_seconds add up every attempt).
[[nodiscard]] Expected<RunResult> run_protocol(const SimulationParams& params,
                                               const ProtocolParams& protocol,
                                               std::optional<SimulationState> initial,
                                               const RunControl& control,
                                               const ProtocolCheckpoint* resume);

}  // namespace shearrev::sim
