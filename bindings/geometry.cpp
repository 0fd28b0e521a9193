// Python bindings of the SSV distance core: segment_distance and min_clearance.
#include <vector>

#include "bindings.hpp"
#include "ssvplan/capsule.hpp"
#include "ssvplan/segment_distance.hpp"

namespace ssvplan::py {

namespace {

std::vector<Capsule> capsules_from(const pyb::handle& segments, const pyb::handle& radii,
                                   const char* segments_name, const char* radii_name) {
  const auto seg = checked_array(segments, segments_name, {-1, 2, 3});
  const pyb::ssize_t count = seg.shape(0);
  const auto rad = checked_array(radii, radii_name, {-1});
  if (rad.shape(0) != count)
    throw pyb::value_error(std::string(radii_name) + ": expected " + std::to_string(count) +
                           " radii (one per segment of " + segments_name + "), got " +
                           std::to_string(rad.shape(0)));
  if (count == 0) throw pyb::value_error(std::string(segments_name) + ": expected at least one segment");
  std::vector<Capsule> out(static_cast<std::size_t>(count));
  const double* s = seg.data();
  const double* r = rad.data();
  for (pyb::ssize_t i = 0; i < count; ++i) {
    if (r[i] < 0.0)
      throw pyb::value_error(std::string(radii_name) + ": radius " + std::to_string(i) +
                             " is negative (" + std::to_string(r[i]) + ")");
    Capsule& c = out[static_cast<std::size_t>(i)];
    c.p0 = Eigen::Vector3d(s[6 * i + 0], s[6 * i + 1], s[6 * i + 2]);
    c.p1 = Eigen::Vector3d(s[6 * i + 3], s[6 * i + 4], s[6 * i + 5]);
    c.radius = r[i];
  }
  return out;
}

}  // namespace

void bind_geometry(pyb::module_& m) {
  pyb::class_<SegmentDistance>(m, "SegmentDistance",
                               "Closest points of two segments (metres): point_a = p0 + s (p1 - p0).")
      .def_readonly("distance", &SegmentDistance::distance, "Distance between the segments (m).")
      .def_readonly("s", &SegmentDistance::s, "Parameter of point_a on the first segment, in [0, 1].")
      .def_readonly("t", &SegmentDistance::t, "Parameter of point_b on the second segment, in [0, 1].")
      .def_readonly("point_a", &SegmentDistance::point_a, "Closest point on the first segment (m).")
      .def_readonly("point_b", &SegmentDistance::point_b, "Closest point on the second segment (m).")
      .def("__repr__", [](const SegmentDistance& d) {
        return "SegmentDistance(distance=" + std::to_string(d.distance) + ", s=" + std::to_string(d.s) +
               ", t=" + std::to_string(d.t) + ")";
      });

  pyb::class_<ClearanceResult>(m, "ClearanceResult",
                               "Minimal signed clearance between two sets of capsules (metres).")
      .def_readonly("clearance", &ClearanceResult::clearance,
                    "Axis distance minus both radii (m); negative when the capsules overlap.")
      .def_readonly("distance", &ClearanceResult::distance, "Distance between the two axes (m).")
      .def_property_readonly(
          "pair", [](const ClearanceResult& r) { return pyb::make_tuple(r.index_a, r.index_b); },
          "(i, j): the capsule of set a and of set b that attain the minimum.")
      .def_readonly("point_a", &ClearanceResult::point_a, "Closest point on capsule i's axis (m).")
      .def_readonly("point_b", &ClearanceResult::point_b, "Closest point on capsule j's axis (m).")
      .def_readonly("direction", &ClearanceResult::direction,
                    "Unit vector from point_b to point_a (always finite).")
      .def("__repr__", [](const ClearanceResult& r) {
        return "ClearanceResult(clearance=" + std::to_string(r.clearance) + ", pair=(" +
               std::to_string(r.index_a) + ", " + std::to_string(r.index_b) + "))";
      });

  m.def(
      "segment_distance",
      [](const pyb::handle& p0, const pyb::handle& p1, const pyb::handle& q0, const pyb::handle& q1) {
        return segment_distance(checked_vector3(p0, "p0"), checked_vector3(p1, "p1"),
                                checked_vector3(q0, "q0"), checked_vector3(q1, "q1"));
      },
      pyb::arg("p0"), pyb::arg("p1"), pyb::arg("q0"), pyb::arg("q1"),
      "Closest points between segment p0-p1 and segment q0-q1 (3-vectors, metres).");

  m.def(
      "min_clearance",
      [](const pyb::handle& segments_a, const pyb::handle& radii_a, const pyb::handle& segments_b,
         const pyb::handle& radii_b) {
        const std::vector<Capsule> a = capsules_from(segments_a, radii_a, "segments_a", "radii_a");
        const std::vector<Capsule> b = capsules_from(segments_b, radii_b, "segments_b", "radii_b");
        ClearanceResult result;
        const Result status = min_clearance(a, b, result);
        if (is_error(status)) throw pyb::value_error(to_string(status));
        return result;
      },
      pyb::arg("segments_a"), pyb::arg("radii_a"), pyb::arg("segments_b"), pyb::arg("radii_b"),
      "Minimal clearance between capsule sets a (M, 2, 3)/(M,) and b (N, 2, 3)/(N,), metres.");
}

}  // namespace ssvplan::py
