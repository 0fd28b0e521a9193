// Status codes returned by the real-time calls of ssvplan.
//
// Convention (as in KDL and Ruckig): 0 is success, positive values are a degraded but usable result,
// negative values are errors where the outputs were left unchanged.
#pragma once

namespace ssvplan {

enum class Result : int {
  Ok = 0,
  ErrorInvalidInput = -1,  ///< NaN or infinite coordinate, negative radius, wrong count
  ErrorEmptyInput = -2,    ///< a query over zero elements
};

constexpr const char* to_string(Result result) noexcept {
  switch (result) {
    case Result::Ok: return "ok";
    case Result::ErrorInvalidInput: return "invalid input (NaN/inf coordinate, negative radius or bad count)";
    case Result::ErrorEmptyInput: return "empty input";
  }
  return "unknown result";
}

constexpr bool is_error(Result result) noexcept { return static_cast<int>(result) < 0; }

}  // namespace ssvplan
