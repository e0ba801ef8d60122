#include "results/sweep.hpp"

#include "core/atomic_file.hpp"
#include "results/flow_fields.hpp"
#include "results/json_fields.hpp"

namespace shearrev::results {

using nlohmann::json;

namespace {

// One key list per struct, for writer and reader (results/json_fields.hpp).
constexpr auto kRecordKeys = [](auto& r, auto&& f) {
  f("name", r.name);
  f("dir", r.dir);
  f("values", r.values);
  f("status", r.status);
  f("error", r.error);
  f("options_sha256", r.options_sha256);
  f("wall_s", r.wall_s);
  f("cpu_s", r.cpu_s);
  f("rank", r.rank);
  f("resumed", r.resumed);
  f("resumed_from_fraction", r.resumed_from_fraction);
  f("seed", r.seed);
};

constexpr auto kSummaryKeys = [](auto& s, auto&& f) {
  f("tool_version", s.tool_version);
  f("config", s.config);
  f("config_sha256", s.config_sha256);
  f("ranks", s.ranks);
  f("threads_per_rank", s.threads_per_rank);
  f("counts.runs", s.counts.runs);
  f("counts.ok", s.counts.ok);
  f("counts.skipped", s.counts.skipped);
  f("counts.failed", s.counts.failed);
  f("counts.missing", s.counts.missing);
  f("counts.interrupted", s.counts.interrupted);
  f("counts.resumed", s.counts.resumed);
  f("tables.csv", s.table_csv);
  f("tables.hdf5", s.table_hdf5);
  f("warnings", s.warnings);
};

constexpr auto kAxisKeys = [](auto& a, auto&& f) {
  f("key", a.key);
  f("values", a.values);
};

constexpr auto kRunFileKeys = [](auto& p, auto&& f) {
  f("tool_version", p.tool_version);
  f("config", p.config);
  f("resolved_config", p.resolved_config);
};

}  // namespace

SweepCounts SweepCounts::of(const std::vector<SweepRunRecord>& runs) {
  SweepCounts c;
  c.runs = runs.size();
  for (const SweepRunRecord& r : runs) {
    c.ok += r.status == "ok" ? 1 : 0;
    c.skipped += r.status == "skipped" ? 1 : 0;
    c.failed += r.status == "failed" ? 1 : 0;
    c.missing += r.status == "missing" ? 1 : 0;
    c.interrupted += r.status == "interrupted" ? 1 : 0;
    c.resumed += r.resumed ? 1 : 0;
  }
  return c;
}

json sweep_run_json(const SweepRunRecord& r) { return detail::write_object(r, kRecordKeys); }

Expected<SweepRunRecord> parse_sweep_run(const json& j, const std::string& where) {
  SweepRunRecord r;
  SHEARREV_RETURN_IF_ERROR(detail::read_object(j, where, r, kRecordKeys));
  return r;
}

json sweep_run_file_json(const SweepRunFile& f) {
  json j = sweep_run_json(f.record);
  j.update(detail::write_object(f, kRunFileKeys));
  j["schema"] = kSweepRunSchema;
  return j;
}

Status write_sweep_run_file(const std::filesystem::path& run_dir, const SweepRunFile& f) {
  return write_file_atomic(run_dir / "run.json", sweep_run_file_json(f).dump(2) + "\n");
}

Expected<SweepRunFile> read_sweep_run_file(const std::filesystem::path& run_dir) {
  const std::string file = (run_dir / "run.json").string();
  SHEARREV_ASSIGN_OR_RETURN(const json j, detail::read_json_file(file, "a sweep run record"));
  SHEARREV_RETURN_IF_ERROR(detail::check_schema(j, file, kSweepRunSchema, true));
  SweepRunFile f;
  SHEARREV_ASSIGN_OR_RETURN(f.record, parse_sweep_run(j, file));
  SHEARREV_RETURN_IF_ERROR(detail::read_object(j, file, f, kRunFileKeys));
  return f;
}

json sweep_json(const SweepSummary& s) {
  json j = detail::write_object(s, kSummaryKeys);
  j["schema"] = kSweepSchema;
  j["keys"] = json::array();
  for (const SweepAxis& a : s.keys) j["keys"].push_back(detail::write_object(a, kAxisKeys));
  j["runs"] = json::array();
  for (const SweepRunRecord& r : s.runs) j["runs"].push_back(sweep_run_json(r));
  return j;
}

Status write_sweep(const std::filesystem::path& dir, const SweepSummary& s) {
  return write_file_atomic(dir / "sweep.json", sweep_json(s).dump(2) + "\n");
}

Expected<SweepSummary> parse_sweep(const json& j, const std::string& file) {
  SHEARREV_RETURN_IF_ERROR(detail::check_schema(j, file, kSweepSchema, true));
  SweepSummary s;
  SHEARREV_RETURN_IF_ERROR(detail::read_object(j, file, s, kSummaryKeys));
  SHEARREV_RETURN_IF_ERROR(detail::read_array(
      j, "keys", file + ": ", [&](const json& e, const std::string& where) -> Status {
        SweepAxis a;
        Status read = detail::read_object(e, where, a, kAxisKeys);
        if (read) s.keys.push_back(std::move(a));
        return read;
      }));
  SHEARREV_RETURN_IF_ERROR(detail::read_array(
      j, "runs", file + ": ", [&](const json& e, const std::string& where) -> Status {
        auto r = parse_sweep_run(e, where);
        if (!r) return r.error();
        s.runs.push_back(std::move(*r));
        return Status::ok();
      }));
  return s;
}

Expected<SweepSummary> read_sweep(const std::filesystem::path& dir) {
  const std::string file = (dir / "sweep.json").string();
  SHEARREV_ASSIGN_OR_RETURN(const json j, detail::read_json_file(file, "a sweep summary"));
  return parse_sweep(j, file);
}

}  // namespace shearrev::results
