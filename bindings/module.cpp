#include "bindings.hpp"

#include "ssvplan/coordination.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace ssvplan::py {

template <class Array>
std::string shape_string(const Array& array) {
  std::ostringstream out;
  out << '(';
  for (pyb::ssize_t i = 0; i < array.ndim(); ++i) out << (i ? ", " : "") << array.shape(i);
  if (array.ndim() == 1) out << ',';
  out << ')';
  return out.str();
}

std::string shape_string(const pyb::buffer_info& info) {
  std::ostringstream out;
  out << '(';
  for (std::size_t i = 0; i < info.shape.size(); ++i) out << (i ? ", " : "") << info.shape[i];
  if (info.shape.size() == 1) out << ',';
  out << ')';
  return out.str();
}

std::string expected_string(std::initializer_list<pyb::ssize_t> shape) {
  std::ostringstream out;
  out << '(';
  std::size_t axis = 0;
  for (pyb::ssize_t extent : shape) {
    out << (axis++ ? ", " : "");
    if (extent >= 0)
      out << extent;
    else
      out << 'n';
  }
  if (shape.size() == 1) out << ',';
  out << ')';
  return out.str();
}

const double* float64_data(const pyb::handle& value, std::initializer_list<pyb::ssize_t> shape) noexcept {
  using Exact = pyb::array_t<double, pyb::array::c_style>;
  if (!Exact::check_(value)) return nullptr;
  const auto* array = pyb::detail::array_proxy(value.ptr());
  if (array->nd != static_cast<int>(shape.size())) return nullptr;
  int axis = 0;
  for (pyb::ssize_t extent : shape) {
    if (extent >= 0 && array->dimensions[axis] != extent) return nullptr;
    ++axis;
  }
  return reinterpret_cast<const double*>(array->data);
}

bool all_finite(const double* values, pyb::ssize_t n) noexcept {
  double sum = 0.0;
  for (pyb::ssize_t i = 0; i < n; ++i) sum += values[i] - values[i];
  return sum == 0.0;
}

pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast> checked_array(
    const pyb::handle& value, const char* name, std::initializer_list<pyb::ssize_t> shape) {
  using Array = pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast>;
  Array array;
  try {
    array = pyb::cast<Array>(value);
  } catch (const pyb::error_already_set&) {
    throw pyb::value_error(std::string(name) + ": expected an array of numbers");
  } catch (const pyb::cast_error&) {
    throw pyb::value_error(std::string(name) + ": expected an array of numbers");
  }
  // Checked without buffer_info or strings: this runs on every call of the hot bindings.
  bool ok = array.ndim() == static_cast<pyb::ssize_t>(shape.size());
  pyb::ssize_t axis = 0;
  for (pyb::ssize_t extent : shape) {
    if (ok && extent >= 0 && array.shape(axis) != extent) ok = false;
    ++axis;
  }
  if (!ok)
    throw pyb::value_error(std::string(name) + ": expected shape " + expected_string(shape) + ", got " +
                           shape_string(array));
  const double* data = array.data();
  for (pyb::ssize_t i = 0; i < array.size(); ++i)
    if (!std::isfinite(data[i])) throw pyb::value_error(std::string(name) + ": contains NaN or infinite values");
  return array;
}

JointVector joint_vector_from(const pyb::handle& value, const char* name, int n) {
  // The common call passes a float64 array of the right length: read it in place.
  if (const double* data = float64_data(value, {n}); data != nullptr && all_finite(data, n)) {
    JointVector q(n);
    std::copy(data, data + n, q.data());
    return q;
  }
  const auto array = checked_array(value, name, {-1});
  if (array.shape(0) != n)
    throw pyb::value_error(std::string(name) + ": expected " + std::to_string(n) + " joint values, got " +
                           std::to_string(array.shape(0)));
  JointVector q(n);
  for (int j = 0; j < n; ++j) q[j] = array.data()[j];
  return q;
}

bool is_boolean(const pyb::handle& v) {
  if (pyb::isinstance<pyb::bool_>(v)) return true;
  const auto type = pyb::type::handle_of(v);
  const std::string type_name = pyb::str(type.attr("__name__"));
  return (type_name == "bool" || type_name == "bool_") && pyb::hasattr(type, "__module__") &&
         pyb::str(type.attr("__module__")).cast<std::string>() == "numpy";
}

bool is_real_number(const pyb::handle& v) {
  if (is_boolean(v) || pyb::isinstance<pyb::array>(v)) return false;
  if (PyFloat_Check(v.ptr()) || PyLong_Check(v.ptr()) || PyIndex_Check(v.ptr())) return true;
  const auto floating = pyb::module_::import("numpy").attr("floating");
  return pyb::isinstance(v, floating);
}

bool load_int_beyond(pyb::handle source, IntArg& arg) {
  if (!source || !PyIndex_Check(source.ptr())) return false;
  const auto index = pyb::reinterpret_steal<pyb::object>(PyNumber_Index(source.ptr()));
  if (!index) {
    PyErr_Clear();
    return false;
  }
  int overflow = 0;
  const long long value = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
  if (value == -1 && PyErr_Occurred() != nullptr) {
    PyErr_Clear();
    return false;
  }
  if (overflow == 0 && value >= std::numeric_limits<int>::min() && value <= std::numeric_limits<int>::max()) {
    arg.value = static_cast<int>(value);
    return true;
  }
  arg.value = 0;
  if (const auto digits = pyb::reinterpret_steal<pyb::object>(PyObject_Str(index.ptr())); digits) {
    arg.beyond = digits.cast<std::string>();
  } else {  // beyond sys.get_int_max_str_digits()
    PyErr_Clear();
    arg.beyond = "an integer of " + pyb::str(index.attr("bit_length")()).cast<std::string>() + " bits";
  }
  return true;
}

int int32_from(const IntArg& arg, const char* name) {
  if (!arg.fits()) throw pyb::value_error(std::string(name) + ": expected an integer of 32 bits, got " + arg.beyond);
  return arg.value;
}

namespace {
PyObject* index_error_type = nullptr;  // ssvplan._core.IndexOutOfRangeError, made at import
}  // namespace

void throw_index_error(const std::string& message) {
  PyErr_SetString(index_error_type != nullptr ? index_error_type : PyExc_IndexError, message.c_str());
  throw pyb::error_already_set();
}

Eigen::Vector3d checked_vector3(const pyb::handle& value, const char* name) {
  if (const double* data = float64_data(value, {3}); data != nullptr && all_finite(data, 3))
    return {data[0], data[1], data[2]};
  const auto array = checked_array(value, name, {3});
  const double* d = array.data();
  return {d[0], d[1], d[2]};
}

}  // namespace ssvplan::py

PYBIND11_MODULE(_core, m) {
  m.doc() = "ssvplan: real-time collision avoidance for manipulators sharing a workspace (C++ core)";
  m.attr("__version__") = SSVPLAN_VERSION_STRING;
  m.def("has_ompl", &ssvplan::coordination_has_ompl,
        "Whether this build has the coordination layer's OMPL strategy (coordination_strategy 'ompl' and 'best').");
  {
    // Both bases: `except ValueError` catches every bad argument, `except IndexError` a bad index.
    const pybind11::tuple bases =
        pybind11::make_tuple(pybind11::handle(PyExc_IndexError), pybind11::handle(PyExc_ValueError));
    ssvplan::py::index_error_type = PyErr_NewExceptionWithDoc(
        "ssvplan._core.IndexOutOfRangeError",
        "An index (robot, pair, zone) out of range: an IndexError and a ValueError.", bases.ptr(), nullptr);
    if (ssvplan::py::index_error_type == nullptr) throw pybind11::error_already_set();
    m.add_object("IndexOutOfRangeError", pybind11::handle(ssvplan::py::index_error_type));
  }
  ssvplan::py::bind_geometry(m);
  ssvplan::py::bind_kinematics(m);
  ssvplan::py::bind_filter(m);
  ssvplan::py::bind_planner(m);
  ssvplan::py::bind_cell(m);
}
