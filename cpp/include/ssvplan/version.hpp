#pragma once

namespace ssvplan {

/// Library version, e.g. "0.1.0" (compiled into ssvplan::kinematics).
const char* version() noexcept;

}  // namespace ssvplan
