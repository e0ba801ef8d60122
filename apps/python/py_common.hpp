#pragma once
/// What every part of the Python module shares: the shearrev.Error exception (a ValueError
/// carrying the library's one-line message), unwrapping Expected/Status into it, zero-copy NumPy
/// views of library-owned samples, and Properties as dicts.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "calibration/profile.hpp"
#include "core/dataset.hpp"
#include "core/status.hpp"

namespace shearrev::python {
namespace py = pybind11;

/// A library Error on its way to Python, where it becomes shearrev.Error (ValueError) with the
/// message as is and the ErrorCode's name in `.code`.
class LibraryError : public std::runtime_error {
 public:
  explicit LibraryError(const Error& error)
      : std::runtime_error(error.message), code_(error.code) {}
  [[nodiscard]] ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

/// Registers shearrev.Error and the translator of LibraryError.
void register_error(py::module_& m);

/// "invalid_argument", "not_found", "parse", "corrupt", "io", "unsupported", "numerical".
[[nodiscard]] const char* error_code_name(ErrorCode code);

[[noreturn]] inline void raise(const Error& error) { throw LibraryError(error); }
/// Raises shearrev.Error with `message` (code invalid_argument): for a bad Python argument.
[[noreturn]] void raise_invalid(const std::string& message);

/// Runs f() with the GIL released (reads, read-offs, fits, simulations) and returns its result.
/// f must not touch Python objects.
template <typename F>
auto without_gil(F&& f) {
  py::gil_scoped_release release;
  return f();
}

template <typename T>
T unwrap(Expected<T>&& e) {
  if (!e) raise(e.error());
  return std::move(e).value();
}
inline void check(const Status& s) {
  if (!s) raise(s.error());
}

/// A read-only 1-D NumPy view of `data` whose base keeps `owner` (the object that holds the
/// samples) alive: no copy.
template <typename T, typename Owner>
py::array view(const std::vector<T>& data, const std::shared_ptr<Owner>& owner,
               py::dtype dtype = py::dtype::of<T>()) {
  auto* keep = new std::shared_ptr<const void>(owner);
  py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<const void>*>(p); });
  py::array a(dtype, {static_cast<py::ssize_t>(data.size())}, {static_cast<py::ssize_t>(sizeof(T))},
              data.data(), base);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}

/// A new NumPy array holding a copy of `data` (for values that are not stored contiguously).
template <typename T>
py::array_t<T> copy_array(const std::vector<T>& data) {
  py::array_t<T> a(static_cast<py::ssize_t>(data.size()));
  if (!data.empty()) std::copy(data.begin(), data.end(), a.mutable_data());
  return a;
}

/// A 1-D array of doubles from any Python sequence or array (copied, converted); `name` names
/// the argument in the error.
[[nodiscard]] std::vector<double> to_vector(const py::handle& values, const char* name);

/// Properties as an ordered dict of str -> str.
[[nodiscard]] py::dict properties_dict(const Properties& properties);

/// A dict of the NumPy arrays `columns` as a pandas.DataFrame (ImportError when pandas is not
/// installed).
[[nodiscard]] py::object data_frame(const py::dict& columns);
/// pandas.DataFrame(records) for a list of dicts.
[[nodiscard]] py::object data_frame_from_records(const py::list& records);

/// A Profile, or a path to one (loaded and validated); shearrev.Error otherwise.
[[nodiscard]] std::shared_ptr<calibration::InstrumentProfile> as_profile(const py::handle& profile);

/// Module parts, defined in py_*.cpp.
void bind_data(py::module_& m);
void bind_reversal(py::module_& m);
void bind_flow(py::module_& m);
void bind_sim(py::module_& m);

}  // namespace shearrev::python
