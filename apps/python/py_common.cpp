// Shared pieces of the Python module (see py_common.hpp).
#include "apps/python/py_common.hpp"

namespace shearrev::python {

namespace {
// The shearrev.Error type; owned by the module (which lives until the interpreter ends).
PyObject* g_error_type = nullptr;
}  // namespace

const char* error_code_name(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kParse:
      return "parse";
    case ErrorCode::kCorrupt:
      return "corrupt";
    case ErrorCode::kIo:
      return "io";
    case ErrorCode::kUnsupported:
      return "unsupported";
    case ErrorCode::kNumerical:
      return "numerical";
    case ErrorCode::kCancelled:
      return "cancelled";
  }
  return "unknown";
}

void raise_invalid(const std::string& message) {
  throw LibraryError(Error{ErrorCode::kInvalidArgument, message});
}

void register_error(py::module_& m) {
  g_error_type = PyErr_NewExceptionWithDoc(
      "shearrev.Error",
      "A failure that an input file, an option or the data caused. str(e) is the library's "
      "one-line message naming the file, the place, the value and what was expected; e.code is "
      "its kind (invalid_argument, not_found, parse, corrupt, io, unsupported, numerical, "
      "cancelled). A "
      "subclass of ValueError.",
      PyExc_ValueError, nullptr);
  if (g_error_type == nullptr) throw py::error_already_set();
  m.attr("Error") = py::reinterpret_borrow<py::object>(g_error_type);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const LibraryError& e) {
      py::object type = py::reinterpret_borrow<py::object>(g_error_type);
      py::object instance = type(e.what());
      instance.attr("code") = error_code_name(e.code());
      PyErr_SetObject(g_error_type, instance.ptr());
    }
  });
}

std::vector<double> to_vector(const py::handle& values, const char* name) {
  if (values.is_none()) return {};
  py::array_t<double, py::array::c_style | py::array::forcecast> a;
  try {
    a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(values);
  } catch (const py::error_already_set&) {
    a = {};
  }
  if (!a) raise_invalid(fmt::format("{}: expected a sequence of numbers", name));
  if (a.ndim() != 1) {
    raise_invalid(fmt::format("{}: expected a 1-D array, got {} dimensions", name, a.ndim()));
  }
  return std::vector<double>(a.data(), a.data() + a.size());
}

py::dict properties_dict(const Properties& properties) {
  py::dict d;
  for (const auto& [key, value] : properties.entries()) d[py::str(key)] = py::str(value);
  return d;
}

py::object data_frame(const py::dict& columns) {
  return py::module_::import("pandas").attr("DataFrame")(columns);
}

py::object data_frame_from_records(const py::list& records) {
  return py::module_::import("pandas").attr("DataFrame").attr("from_records")(records);
}

}  // namespace shearrev::python
