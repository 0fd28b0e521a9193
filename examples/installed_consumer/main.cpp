// Minimal consumer of the installed package: one capsule-set clearance query, checked.
#include <array>
#include <cstdio>

#include <ssvplan/ssvplan.hpp>
#include <ssvplan/version.hpp>

int main() {
  const std::array<ssvplan::Capsule, 2> arm_a{{{{0, 0, 0.4}, {0.6, 0, 0.5}, 0.08},
                                               {{0.6, 0, 0.5}, {0.9, 0.1, 0.4}, 0.05}}};
  const std::array<ssvplan::Capsule, 1> arm_b{{{{0.9, -0.5, 0.4}, {0.9, 0.5, 0.4}, 0.05}}};
  ssvplan::ClearanceResult result;
  const ssvplan::Result status = ssvplan::min_clearance(arm_a, arm_b, result);
  std::printf("ssvplan %s: %s, clearance %.6f m between capsules %d and %d\n", ssvplan::version(),
              ssvplan::to_string(status), result.clearance, result.index_a, result.index_b);
  return status == ssvplan::Result::Ok && result.clearance < 0.0 ? 0 : 1;
}
