#pragma once
/// The C++ objects behind the module's Python classes. Samples stay where the library put them
/// (std::vector<double> inside a Dataset or a CalibratedTrace); Python objects hold a
/// shared_ptr to their owner, and NumPy views keep that owner alive through their base.
#include <cstddef>
#include <memory>
#include <string>

#include "calibration/calibrated_trace.hpp"
#include "calibration/profile.hpp"
#include "core/dataset.hpp"

namespace shearrev::python {

using DatasetPtr = std::shared_ptr<Dataset>;
using ProfilePtr = std::shared_ptr<calibration::InstrumentProfile>;

/// Block `index` of a dataset.
struct BlockRef {
  DatasetPtr owner;
  std::size_t index = 0;
  [[nodiscard]] const Block& get() const { return owner->blocks[index]; }
};

/// Channel `index` of block `block` of a dataset.
struct ChannelRef {
  DatasetPtr owner;
  std::size_t block = 0;
  std::size_t index = 0;
  [[nodiscard]] const Block& get_block() const { return owner->blocks[block]; }
  [[nodiscard]] const Channel& get() const { return owner->blocks[block].channels[index]; }
};

/// A calibrated trace and what the read-off needs to record where it came from.
struct TraceData {
  calibration::CalibratedTrace trace;
  std::string file;       ///< the data file ("" for a dataset made from arrays)
  std::string block;      ///< the block calibrated
  Properties properties;  ///< the dataset's properties, then the block's (temperature_C, ...)
  ProfilePtr profile;
};
using TracePtr = std::shared_ptr<TraceData>;

}  // namespace shearrev::python
