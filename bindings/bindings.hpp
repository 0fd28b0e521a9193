// Shared helpers of the Python bindings: argument checks that raise ValueError naming the argument.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

#include <Eigen/Core>

#include "ssvplan/robot_model.hpp"

namespace ssvplan::py {

namespace pyb = pybind11;

void bind_geometry(pyb::module_& m);
void bind_planner(pyb::module_& m);
void bind_kinematics(pyb::module_& m);
void bind_filter(pyb::module_& m);
void bind_cell(pyb::module_& m);

/// The Python RobotModel: owns a C++ RobotModel and the RobotData workspace built from it, so nothing
/// it hands out can outlive what it refers to (KDL's Python binding segfaults when a chain dies first).
struct PyRobot {
  explicit PyRobot(RobotModel m) : model(std::move(m)), data(model) {}
  RobotModel model;
  RobotData data;
};

/// The data of value when it already is a C-contiguous float64 numpy array of the given shape (-1 = any
/// extent), borrowed: no conversion, no new array, no reference kept. nullptr otherwise (then convert with
/// checked_array, which also makes the error message). Finiteness is not checked here.
const double* float64_data(const pyb::handle& value, std::initializer_list<pyb::ssize_t> shape) noexcept;

/// True when the n values are all finite (one test for all: x - x is 0 only for finite x).
bool all_finite(const double* values, pyb::ssize_t n) noexcept;

/// A float64 array of the given shape (-1 = any extent), C-contiguous, all finite; else ValueError.
pyb::array_t<double, pyb::array::c_style | pyb::array::forcecast> checked_array(
    const pyb::handle& value, const char* name, std::initializer_list<pyb::ssize_t> shape);

/// A finite joint vector of exactly n values; else ValueError naming the argument ("expected n, got m").
JointVector joint_vector_from(const pyb::handle& value, const char* name, int n);

/// A finite 3-vector from any sequence of three numbers; else ValueError naming the argument.
Eigen::Vector3d checked_vector3(const pyb::handle& value, const char* name);

std::string shape_string(const pyb::buffer_info& info);

/// True for Python's bool and numpy's (numpy.bool_ in numpy 1, numpy.bool in 2: no Python bool), which
/// the number arguments refuse: a True written for a 1 is a mistake more likely than not.
bool is_boolean(const pyb::handle& v);

/// A real number as the number arguments take it: a Python int or float, an integer with __index__
/// (numpy.int64), or a numpy floating scalar (numpy.float32); not a bool, an array (0-d ones too), a str,
/// a complex, a Decimal or a Fraction.
bool is_real_number(const pyb::handle& v);

/// A Python integer argument of any size. pybind11's int caster refuses an int beyond the C++ type with a
/// TypeError that names nothing (a caster does not know the argument's name); IntArg's caster loads every
/// integer, and the binding names the argument when it checks the value: int32_from(arg, "name"), or the
/// range check of an index. It accepts what the int caster accepts (int, bool, numpy integers, objects
/// with __index__); anything else (a float, numpy's floats too, a str) is refused with pybind11's TypeError.
struct IntArg {
  int value{};         // the value, when it fits in an int
  std::string beyond;  // else the value in decimal (then value is 0); empty when it fits
  bool fits() const noexcept { return beyond.empty(); }
  /// Every digit of the value, for messages.
  std::string str() const { return fits() ? std::to_string(value) : beyond; }
};

/// The caster's second try, for an integer beyond an int: true (and arg.beyond set) when source is a
/// Python int or has __index__, false (no Python error set) otherwise.
bool load_int_beyond(pyb::handle source, IntArg& arg);

/// The value as an int; else ValueError "name: expected an integer of 32 bits, got 1180591620717411303424".
int int32_from(const IntArg& arg, const char* name);

/// Raises ssvplan.IndexOutOfRangeError (a subclass of both IndexError and ValueError: bad input raises
/// ValueError everywhere in ssvplan, and Python code that indexes expects IndexError) with the message,
/// which names the index and the range.
[[noreturn]] void throw_index_error(const std::string& message);

}  // namespace ssvplan::py

namespace pybind11::detail {
template <>
struct type_caster<ssvplan::py::IntArg> {
  // The int caster's name, so that the stubs keep their types.
  PYBIND11_TYPE_CASTER(ssvplan::py::IntArg, io_name("typing.SupportsInt | typing.SupportsIndex", "int"));
  bool load(handle source, bool convert) {
    // Integers only: pybind11's int caster, converting, also truncates what has __int__ and no __index__
    // (numpy.float32(2.5) gave 2, as a Decimal or a Fraction did).
    if (!source || PyIndex_Check(source.ptr()) == 0) return false;
    make_caster<int> fits;
    if (fits.load(source, convert)) {
      value.value = cast_op<int>(fits);
      return true;
    }
    return ssvplan::py::load_int_beyond(source, value);
  }
  static handle cast(const ssvplan::py::IntArg& arg, return_value_policy, handle) {
    if (arg.fits()) return PyLong_FromLong(arg.value);
    return PyLong_FromString(arg.beyond.c_str(), nullptr, 10);
  }
};
}  // namespace pybind11::detail
