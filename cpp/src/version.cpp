#include "ssvplan/version.hpp"

namespace ssvplan {

const char* version() noexcept { return SSVPLAN_VERSION_STRING; }

}  // namespace ssvplan
