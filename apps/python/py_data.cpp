// shearrev.read / write / Dataset / Block / Channel / Profile / calibrate / CalibratedTrace.
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "apps/python/py_common.hpp"
#include "apps/python/py_types.hpp"
#include "calibration/calibrate.hpp"
#include "calibration/profile_toml.hpp"
#include "io/readers.hpp"

namespace shearrev::python {
namespace fs = std::filesystem;

namespace {

py::object channel_time(const ChannelRef& ref) {
  const Channel& c = ref.get();
  if (c.time_base) return py::make_tuple(c.time_base->t0_s, c.time_base->dt_s);
  if (!c.time_channel.empty()) {
    const Block& b = ref.get_block();
    for (std::size_t i = 0; i < b.channels.size(); ++i) {
      const Channel& t = b.channels[i];
      if (t.name == c.time_channel && t.decoded) return view(t.samples, ref.owner);
    }
  }
  return py::none();
}

std::size_t block_index(const Dataset& d, const py::object& block) {
  if (py::isinstance<py::str>(block)) {
    const std::string name = block.cast<std::string>();
    for (std::size_t i = 0; i < d.blocks.size(); ++i) {
      if (d.blocks[i].name == name) return i;
    }
    std::string names;
    for (const auto& b : d.blocks) names += (names.empty() ? "" : ", ") + b.name;
    raise(make_error(ErrorCode::kNotFound, "{}: no block named '{}'; the file has: {}", d.path,
                     name, names));
  }
  if (!py::isinstance<py::int_>(block)) raise_invalid("block: expected an index or a block name");
  long long k = block.cast<long long>();
  const auto n = static_cast<long long>(d.blocks.size());
  if (k < 0) k += n;
  if (k < 0 || k >= n) {
    raise(make_error(ErrorCode::kNotFound, "{}: block {} out of range; the file has {} block(s)",
                     d.path, block.cast<long long>(), n));
  }
  return static_cast<std::size_t>(k);
}

ChannelRef channel_ref(const BlockRef& b, const std::string& name) {
  const Block& block = b.get();
  const Channel* c = unwrap(require_channel(block, name, b.owner->path));
  return ChannelRef{b.owner, b.index, static_cast<std::size_t>(c - block.channels.data())};
}

Dataset dataset_from_arrays(const py::dict& channels, const py::object& units,
                            const py::object& time, const py::object& properties,
                            const std::string& name, const std::string& path) {
  Dataset d;
  d.format = "arrays";
  d.path = path;
  Block b;
  b.name = name;
  if (!properties.is_none()) {
    for (const auto& [k, v] : properties.cast<py::dict>()) {
      b.properties.set(py::str(k).cast<std::string>(), py::str(v).cast<std::string>());
    }
  }
  std::optional<std::string> time_channel;
  std::optional<TimeBase> time_base;
  if (py::isinstance<py::str>(time)) {
    time_channel = time.cast<std::string>();
    if (!channels.contains(*time_channel)) {
      raise_invalid(fmt::format("time: '{}' is not one of the channels", *time_channel));
    }
  } else if (!time.is_none()) {
    const auto pair = time.cast<std::pair<double, double>>();
    if (!(pair.second > 0.0) || !std::isfinite(pair.first)) {
      raise_invalid(fmt::format("time: (t0_s, dt_s) = ({}, {}); expected a finite t0 and dt > 0",
                                pair.first, pair.second));
    }
    time_base = TimeBase{pair.first, pair.second};
  }
  const py::dict unit_map = units.is_none() ? py::dict() : units.cast<py::dict>();
  for (const auto& [k, v] : channels) {
    const std::string cname = py::str(k).cast<std::string>();
    std::string unit;
    if (unit_map.contains(k)) unit = py::str(unit_map[k]).cast<std::string>();
    Channel c = make_channel(cname, to_vector(v, cname.c_str()), unit);
    if (time_base) c.time_base = time_base;
    if (time_channel && cname != *time_channel) c.time_channel = *time_channel;
    b.channels.push_back(std::move(c));
  }
  d.blocks.push_back(std::move(b));
  return d;
}

py::object block_frame(const BlockRef& b) {
  py::dict columns;
  for (std::size_t i = 0; i < b.get().channels.size(); ++i) {
    const Channel& c = b.get().channels[i];
    if (c.decoded) columns[py::str(c.name)] = view(c.samples, b.owner);
  }
  return data_frame(columns);
}

py::dict trace_dict(const TraceData& t) {
  const auto& c = t.trace;
  py::dict d;
  d["file"] = t.file;
  d["block"] = t.block;
  d["samples"] = c.time_s.size();
  d["motion_start_index"] = c.motion_start_index;
  d["motion_end_index"] = c.motion_end_index;
  d["motion_start_time_s"] = c.motion_start_time_s;
  d["motion_end_time_s"] = c.motion_end_time_s;
  d["has_baseline_before"] = c.has_baseline_before;
  d["has_baseline_after"] = c.has_baseline_after;
  d["baseline_before_end"] = c.baseline_before_end;
  d["baseline_after_begin"] = c.baseline_after_begin;
  d["torque_offset_V"] = c.torque_offset_V;
  d["strain_offset_V"] = c.strain_offset_V;
  d["drift_removed"] = c.drift_removed;
  d["drift_Pa_per_s"] = c.drift_Pa_per_s;
  d["torque_time_constant_s"] = c.torque_time_constant_s;
  d["torque_time_constant_known"] = c.torque_time_constant_known;
  d["stress_resolution_Pa"] = c.stress_resolution_Pa;
  d["stress_per_volt_Pa"] = c.stress_per_volt_Pa;
  d["strain_per_volt"] = c.strain_per_volt;
  d["warnings"] = c.warnings;
  return d;
}

/// True where a sample lies outside the motion (the rest baselines), which the read-off does
/// not analyse.
/// The trace's times as NumPy: a zero-copy view of stored times; a uniform time base (nothing
/// stored) is computed into a new read-only array.
py::array trace_times(const TracePtr& t) {
  const SampleTimes& times = t->trace.time_s;
  if (!times.is_uniform()) return view(times.stored(), t);
  py::array a = copy_array(times.to_vector());
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

py::array_t<bool> motion_mask(const calibration::CalibratedTrace& c) {
  py::array_t<bool> a(static_cast<py::ssize_t>(c.time_s.size()));
  bool* out = a.mutable_data();
  for (std::size_t i = 0; i < c.time_s.size(); ++i) {
    out[i] = i < c.motion_start_index || i >= c.motion_end_index;
  }
  return a;
}

}  // namespace

ProfilePtr as_profile(const py::handle& profile) {
  if (py::isinstance<calibration::InstrumentProfile>(profile)) return profile.cast<ProfilePtr>();
  const py::object fspath = py::module_::import("os").attr("fspath");
  std::string path;
  try {
    path = fspath(profile).cast<std::string>();
  } catch (const py::error_already_set&) {
    raise_invalid("profile: expected a shearrev.Profile or the path of a profile TOML file");
  }
  return std::make_shared<calibration::InstrumentProfile>(unwrap(calibration::load_profile(path)));
}

void bind_data(py::module_& m) {
  py::class_<Dataset, DatasetPtr> dataset_class(m, "Dataset", R"doc(
A file as shearrev reads it: blocks (a CSV file, an LVM segment, a TDMS group, a TRIOS step,
...) of channels. Units are SI where the reader converted them (the unit as written is in the
channel's properties['original_unit']). Made by shearrev.read() or Dataset.from_arrays().)doc");
  dataset_class
      .def_property_readonly(
          "format", [](const Dataset& d) { return d.format; },
          "Format: csv, lvm, tdms, hdf5, trios, rheocompass, reptate, arrays.")
      .def_property_readonly(
          "path", [](const Dataset& d) { return d.path; }, "The file read.")
      .def_property_readonly(
          "properties", [](const Dataset& d) { return properties_dict(d.properties); },
          "File-level metadata (dict of str).")
      .def_property_readonly(
          "blocks",
          [](const DatasetPtr& d) {
            std::vector<BlockRef> out;
            for (std::size_t i = 0; i < d->blocks.size(); ++i) out.push_back({d, i});
            return out;
          },
          "The blocks, in file order.")
      .def(
          "__getitem__",
          [](const DatasetPtr& d, const py::object& key) {
            return BlockRef{d, block_index(*d, key)};
          },
          py::arg("block"), "A block by index or name (shearrev.Error when absent).")
      .def("__len__", [](const Dataset& d) { return d.blocks.size(); })
      .def("__repr__",
           [](const Dataset& d) {
             return fmt::format("<shearrev.Dataset {} '{}', {} block(s)>", d.format, d.path,
                                d.blocks.size());
           })
      .def_static(
          "from_arrays",
          [](const py::dict& channels, const py::object& units, const py::object& time,
             const py::object& properties, const std::string& name, const std::string& path) {
            return std::make_shared<Dataset>(
                dataset_from_arrays(channels, units, time, properties, name, path));
          },
          py::arg("channels"), py::arg("units") = py::none(), py::arg("time") = py::none(),
          py::arg("properties") = py::none(), py::arg("name") = "data", py::arg("path") = "",
          R"doc(
A one-block Dataset from arrays (copied): channels = {name: 1-D array}, units = {name: unit}
(SI expected: 'Pa', 's', '' for strain, 'V' for voltages), time = the name of the explicit time
channel [s] or (t0_s, dt_s) for uniform sampling, properties = block metadata (e.g.
{'temperature_C': 20}). Calibrate it with a direct-form profile (stress/strain columns) or a
voltage profile.)doc");

  py::class_<BlockRef>(m, "Block", "One block of a Dataset: named channels and properties.")
      .def_property_readonly(
          "name", [](const BlockRef& b) { return b.get().name; },
          "The block name (file stem, LVM segment, TDMS group, TRIOS step, ...).")
      .def_property_readonly(
          "properties", [](const BlockRef& b) { return properties_dict(b.get().properties); },
          "Block metadata (dict of str), e.g. temperature_C, sample_rate_hz.")
      .def_property_readonly(
          "channels",
          [](const BlockRef& b) {
            std::vector<ChannelRef> out;
            for (std::size_t i = 0; i < b.get().channels.size(); ++i) {
              out.push_back({b.owner, b.index, i});
            }
            return out;
          },
          "The channels, in file order.")
      .def_property_readonly(
          "channel_names",
          [](const BlockRef& b) {
            std::vector<std::string> out;
            for (const auto& c : b.get().channels) out.push_back(c.name);
            return out;
          },
          "The channel names, in file order.")
      .def("__getitem__", &channel_ref, py::arg("name"),
           "A channel by name (exact, then case-insensitive); shearrev.Error listing the "
           "channels when absent.")
      .def("__contains__",
           [](const BlockRef& b, const std::string& name) {
             return b.get().find_channel(name) != nullptr;
           })
      .def("__len__", [](const BlockRef& b) { return b.get().channels.size(); })
      .def("to_pandas", &block_frame,
           "The decoded channels as a pandas.DataFrame (needs pandas; channels of one length).")
      .def("__repr__", [](const BlockRef& b) {
        return fmt::format("<shearrev.Block '{}': {}>", b.get().name, b.get().channel_list());
      });

  py::class_<ChannelRef>(m, "Channel", "One channel: samples, unit, time base, properties.")
      .def_property_readonly(
          "name", [](const ChannelRef& c) { return c.get().name; }, "The name as in the file.")
      .def_property_readonly(
          "unit", [](const ChannelRef& c) { return c.get().unit; },
          "SI unit when the reader converted it (Pa, s, N m, Pa s, 1/s, ...), else as written.")
      .def_property_readonly(
          "values",
          [](const ChannelRef& c) -> py::object {
            if (!c.get().decoded) return py::none();
            return view(c.get().samples, c.owner);
          },
          "The samples as a read-only float64 NumPy array viewing the library's memory (no "
          "copy; it keeps the Dataset alive). None when the channel was not decoded.")
      .def_property_readonly(
          "count", [](const ChannelRef& c) { return c.get().count; },
          "Samples in the file (also when not decoded).")
      .def_property_readonly(
          "decoded", [](const ChannelRef& c) { return c.get().decoded; },
          "True when the samples were decoded (read(channels=...) decodes only those named).")
      .def_property_readonly(
          "time", &channel_time,
          "The time base: (t0_s, dt_s) for uniform sampling [s], else the explicit time "
          "channel's values [s] (a view), else None.")
      .def_property_readonly(
          "time_channel", [](const ChannelRef& c) { return c.get().time_channel; },
          "Name of the explicit time channel ('' when none).")
      .def(
          "times",
          [](const ChannelRef& c) {
            auto t =
                without_gil([&] { return sample_times(c.get_block(), c.get(), c.owner->path); });
            return copy_array(unwrap(std::move(t)));
          },
          "The time [s] of every sample (a new array).")
      .def_property_readonly(
          "properties", [](const ChannelRef& c) { return properties_dict(c.get().properties); },
          "Channel metadata (dict of str), e.g. original_unit, TDMS properties.")
      .def("__len__", [](const ChannelRef& c) { return c.get().count; })
      .def("__repr__", [](const ChannelRef& c) {
        return fmt::format("<shearrev.Channel '{}' [{}], {} samples>", c.get().name, c.get().unit,
                           c.get().count);
      });

  m.def(
      "read",
      [](const fs::path& path, const std::optional<std::vector<std::string>>& channels,
         bool metadata_only, unsigned threads) {
        ReadOptions options;
        if (channels) options.channels = *channels;
        options.metadata_only = metadata_only;
        options.threads = threads;
        auto data = without_gil([&] { return io::read_any(path, options); });
        return std::make_shared<Dataset>(unwrap(std::move(data)));
      },
      py::arg("path"), py::arg("channels") = py::none(), py::arg("metadata_only") = false,
      py::arg("threads") = 0u,
      R"doc(
Reads any file `shearrev info` reads (delimited text, LVM, TDMS, shearrev HDF5, TRIOS LIMS,
RheoCompass, RepTate) into a Dataset. channels: names to decode (others keep name, unit and
count); metadata_only: decode no samples; threads: threads for large text files (0, the
default: every core; the samples are the same for every value). Units are converted to SI on
reading. The GIL is released while the file is read. Errors raise shearrev.Error naming the file and the place.)doc");

  m.def(
      "write",
      [](const DatasetPtr& dataset, const fs::path& path) {
        check(without_gil([&] { return io::write_any(*dataset, path); }));
      },
      py::arg("dataset"), py::arg("path"),
      "Writes a Dataset as CSV, LVM, TDMS or HDF5, chosen by the extension of `path` "
      "(.csv/.txt/.tsv, .lvm, .tdms, .h5/.hdf5), atomically.");

  py::class_<calibration::InstrumentProfile, ProfilePtr>(m, "Profile", R"doc(
An instrument profile (calibration/*.toml): gains, offsets, geometry, transducer time
constant and optional solvent model, validated on loading.)doc")
      .def_static(
          "load",
          [](const fs::path& path) {
            return std::make_shared<calibration::InstrumentProfile>(
                unwrap(calibration::load_profile(path)));
          },
          py::arg("path"), "Loads and validates a profile TOML file (shearrev.Error otherwise).")
      .def_readonly("name", &calibration::InstrumentProfile::name, "[instrument] name.")
      .def_readonly("path", &calibration::InstrumentProfile::source_path, "The TOML file read.")
      .def_readonly("valid_from", &calibration::InstrumentProfile::valid_from,
                    "[instrument] valid_from, an ISO date.")
      .def_readonly("version", &calibration::InstrumentProfile::version,
                    "Profile version (>= 1; `shearrev calibrate` writes version + 1).")
      .def_readonly("direct", &calibration::InstrumentProfile::direct,
                    "True: the file holds stress [Pa] and strain; False: DAQ voltages.")
      .def_property_readonly(
          "geometry",
          [](const calibration::InstrumentProfile& p) -> py::object {
            if (!p.has_geometry) return py::none();
            py::dict g;
            g["kind"] = calibration::geometry_kind_name(p.geometry.kind);
            g["radius_m"] = p.geometry.radius_m;
            g["cone_angle_rad"] = p.geometry.cone_angle_rad;
            g["gap_m"] = p.geometry.gap_m;
            return g;
          },
          "{'kind', 'radius_m' [m], 'cone_angle_rad' [rad], 'gap_m' [m]} or None.")
      .def_property_readonly(
          "time_constant_s",
          [](const calibration::InstrumentProfile& p) -> py::object {
            const bool given =
                p.direct ? p.direct_channels.time_constant_given : p.torque.time_constant_given;
            if (!given) return py::none();
            return py::float_(p.direct ? p.direct_channels.time_constant_s
                                       : p.torque.time_constant_s);
          },
          "Transducer first-order time constant [s] (None when the profile does not state it).")
      .def_property_readonly(
          "required_channels", &calibration::required_channels,
          "The channel names calibration reads (pass them to read(channels=...)).")
      .def_property_readonly(
          "solvent_model",
          [](const calibration::InstrumentProfile& p) -> py::object {
            if (!p.solvent) return py::none();
            return py::str(p.solvent->model);
          },
          "The [solvent] model name, or None.")
      .def("__repr__", [](const calibration::InstrumentProfile& p) {
        return fmt::format("<shearrev.Profile '{}' ({})>", p.name, p.source_path);
      });

  py::class_<TraceData, TracePtr>(m, "CalibratedTrace", R"doc(
A calibrated trace: time_s [s], stress_Pa [Pa] (offset and drift removed) and strain [-] as
read-only NumPy views (no copy), the motion window and the baselines, and what calibration did
(offsets, drift, stress resolution, warnings). Made by shearrev.calibrate().)doc")
      .def_property_readonly(
          "time_s", [](const TracePtr& t) { return trace_times(t); },
          "Sample times [s] (a view of the stored times; computed from a uniform time base).")
      .def_property_readonly(
          "stress_Pa", [](const TracePtr& t) { return view(t->trace.stress_Pa, t); },
          "Shear stress [Pa].")
      .def_property_readonly(
          "strain", [](const TracePtr& t) { return view(t->trace.strain, t); },
          "Strain [-], zero at the rest baseline before motion.")
      .def_property_readonly(
          "mask", [](const TracePtr& t) { return motion_mask(t->trace); },
          "Boolean array, True where the sample lies outside the motion (the rest baselines, "
          "used for offsets and drift but not analysed). The read-off's own mask is "
          "ReversalResult.masked.")
      .def_property_readonly(
          "file", [](const TracePtr& t) { return t->file; },
          "The data file ('' for a Dataset made from arrays).")
      .def_property_readonly(
          "block", [](const TracePtr& t) { return t->block; }, "The block calibrated.")
      .def_property_readonly(
          "profile", [](const TracePtr& t) { return t->profile; }, "The Profile used.")
      .def_property_readonly(
          "properties", [](const TracePtr& t) { return properties_dict(t->properties); },
          "The file's and the block's metadata (temperature_C, ...).")
      .def_property_readonly(
          "motion_start_time_s", [](const TracePtr& t) { return t->trace.motion_start_time_s; },
          "Start of motion: the rest line meets the first leg [s].")
      .def_property_readonly(
          "motion_end_time_s", [](const TracePtr& t) { return t->trace.motion_end_time_s; },
          "Stop of motion [s].")
      .def_property_readonly(
          "torque_offset_V", [](const TracePtr& t) { return t->trace.torque_offset_V; },
          "Torque offset used [V] (stress offset [Pa] for a direct profile).")
      .def_property_readonly(
          "strain_offset_V", [](const TracePtr& t) { return t->trace.strain_offset_V; },
          "Strain offset used [V] (strain for a direct profile).")
      .def_property_readonly(
          "drift_removed", [](const TracePtr& t) { return t->trace.drift_removed; },
          "True when a linear stress drift between the baselines was removed.")
      .def_property_readonly(
          "drift_Pa_per_s", [](const TracePtr& t) { return t->trace.drift_Pa_per_s; },
          "Stress drift removed between the baselines [Pa/s].")
      .def_property_readonly(
          "stress_resolution_Pa", [](const TracePtr& t) { return t->trace.stress_resolution_Pa; },
          "Stress quantisation step [Pa].")
      .def_property_readonly(
          "warnings", [](const TracePtr& t) { return t->trace.warnings; },
          "Calibration warnings, one line each, naming the file.")
      .def(
          "to_dict", [](const TracePtr& t) { return trace_dict(*t); },
          "The scalar diagnostics of calibration (JSON-compatible; names as the library's "
          "CalibratedTrace fields, units in the names).")
      .def(
          "to_pandas",
          [](const TracePtr& t) {
            py::dict columns;
            columns["time_s"] = trace_times(t);
            columns["stress_Pa"] = view(t->trace.stress_Pa, t);
            columns["strain"] = view(t->trace.strain, t);
            columns["mask"] = motion_mask(t->trace);
            return data_frame(columns);
          },
          "time_s, stress_Pa, strain, mask as a pandas.DataFrame (needs pandas).")
      .def("__len__", [](const TracePtr& t) { return t->trace.time_s.size(); })
      .def("__repr__", [](const TracePtr& t) {
        return fmt::format("<shearrev.CalibratedTrace '{}' block '{}', {} samples>", t->file,
                           t->block, t->trace.time_s.size());
      });

  m.def(
      "calibrate",
      [](const DatasetPtr& dataset, const py::object& profile_or_path, const py::object& block,
         bool remove_drift, double drift_warning_fraction, double resolution_warning_fraction) {
        const ProfilePtr profile = as_profile(profile_or_path);
        const std::size_t k = block_index(*dataset, block);
        calibration::CalibrationOptions options{
            .remove_drift = remove_drift,
            .drift_warning_fraction = drift_warning_fraction,
            .resolution_warning_fraction = resolution_warning_fraction};
        check(options.validate());
        auto out = std::make_shared<TraceData>();
        const Block& b = dataset->blocks[k];
        out->file = dataset->path;
        out->block = b.name;
        out->profile = profile;
        out->properties = dataset->properties;
        for (const auto& [key, value] : b.properties.entries()) out->properties.set(key, value);
        check(without_gil([&] {
          return calibration::calibrate_block_into(b, *profile, dataset->path, options, out->trace);
        }));
        return out;
      },
      py::arg("dataset"), py::arg("profile"), py::arg("block") = 0, py::arg("remove_drift") = true,
      py::arg("drift_warning_fraction") = 0.05, py::arg("resolution_warning_fraction") = 0.05,
      R"doc(
Calibrates one block (index or name) of a Dataset with a Profile (or its path): volts -> stress [Pa] and
strain [-] (or a direct stress/strain file as is), offsets (numbers or "auto" from the rest
baseline), linear drift between the baselines (remove_drift), motion window. Warnings when the
drift removed exceeds drift_warning_fraction of the median |stress| or the stress resolution
exceeds resolution_warning_fraction of it. The GIL is released meanwhile.)doc");
}

}  // namespace shearrev::python
