// Segment and capsule distance: exact cases, properties, and a quad-precision reference.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "ssvplan/capsule.hpp"
#include "ssvplan/segment_distance.hpp"

namespace {

using Eigen::Vector3d;
using ssvplan::segment_distance;

struct ExactCase {
  const char* name;
  Vector3d p0, p1, q0, q1;
  double distance;
};

std::vector<ExactCase> exact_cases() {
  return {
      {"parallel overlapping", {0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {1.5, 1, 0}, 1.0},
      {"parallel disjoint", {0, 0, 0}, {1, 0, 0}, {2, 1, 0}, {3, 1, 0}, std::sqrt(2.0)},
      {"collinear overlapping", {0, 0, 0}, {1, 0, 0}, {0.5, 0, 0}, {2, 0, 0}, 0.0},
      {"collinear disjoint", {0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}, 1.0},
      {"crossing", {-1, 0, 0}, {1, 0, 0}, {0, -1, 0}, {0, 1, 0}, 0.0},
      {"skew", {-1, 0, 0}, {1, 0, 0}, {0, -1, 1}, {0, 1, 1}, 1.0},
      {"both clamped", {0, 0, 0}, {1, 0, 0}, {2, -1, 0}, {0.5, 2, 0}, 1.0 / std::sqrt(5.0)},
      {"point vs segment", {0.5, 1, 0}, {0.5, 1, 0}, {0, 0, 0}, {1, 0, 0}, 1.0},
      {"point vs point", {0, 0, 0}, {0, 0, 0}, {1, 1, 1}, {1, 1, 1}, std::sqrt(3.0)},
      {"nearly parallel 1e-12", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1 - 1e-12, 0}, 1.0 - 1e-12},
  };
}

void expect_consistent(const ssvplan::SegmentDistance& r, const Vector3d& p0, const Vector3d& p1, const Vector3d& q0,
                       const Vector3d& q1, double tol) {
  EXPECT_GE(r.s, 0.0);
  EXPECT_LE(r.s, 1.0);
  EXPECT_GE(r.t, 0.0);
  EXPECT_LE(r.t, 1.0);
  EXPECT_LE((r.point_a - (p0 + r.s * (p1 - p0))).norm(), tol);
  EXPECT_LE((r.point_b - (q0 + r.t * (q1 - q0))).norm(), tol);
  EXPECT_NEAR((r.point_a - r.point_b).norm(), r.distance, tol);
}

TEST(SegmentDistance, ExactCases) {
  for (const ExactCase& c : exact_cases()) {
    SCOPED_TRACE(c.name);
    const auto r = segment_distance(c.p0, c.p1, c.q0, c.q1);
    EXPECT_NEAR(r.distance, c.distance, 1e-15) << c.name;
    expect_consistent(r, c.p0, c.p1, c.q0, c.q1, 1e-15);
  }
}

TEST(SegmentDistance, ExactCasesFarFromOrigin) {
  const Vector3d offset(1000.0, -1000.0, 1000.0);
  for (const ExactCase& c : exact_cases()) {
    SCOPED_TRACE(c.name);
    const auto r = segment_distance(c.p0 + offset, c.p1 + offset, c.q0 + offset, c.q1 + offset);
    // The translated inputs are themselves rounded (1000 + 1e-12 is not exact), so compare against the
    // distance of the rounded inputs at the rounding level of 1000 m coordinates.
    EXPECT_NEAR(r.distance, c.distance, 1e-12) << c.name;
    expect_consistent(r, c.p0 + offset, c.p1 + offset, c.q0 + offset, c.q1 + offset, 1e-12);
  }
}

TEST(SegmentDistance, BothClampedPointsAreTheEndpoints) {
  // The naive independent clamping reports 0.5 here; the true closest pair is a's end (1,0,0) and the
  // foot of the perpendicular on b.
  const auto r = segment_distance({0, 0, 0}, {1, 0, 0}, {2, -1, 0}, {0.5, 2, 0});
  EXPECT_DOUBLE_EQ(r.s, 1.0);
  EXPECT_NEAR(r.t, 0.4, 1e-15);
  EXPECT_NEAR(r.point_b.x(), 1.4, 1e-15);
  EXPECT_NEAR(r.point_b.y(), 0.2, 1e-15);
}

TEST(SegmentDistance, NonFiniteInputDoesNotCrash) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto r = segment_distance({nan, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0});
  EXPECT_FALSE(std::isfinite(r.distance));
  EXPECT_GE(r.s, 0.0);
  EXPECT_LE(r.s, 1.0);
}

// ---------------------------------------------------------------------------------------------------
// Quad-precision reference: the minimum of |r + s d1 - t d2|^2 over the unit square is attained at the
// interior critical point or on one of the four edges; evaluate all candidates in __float128.
using quad = __float128;

struct QVec {
  quad x, y, z;
};
QVec qsub(const Vector3d& a, const Vector3d& b) {
  return {quad(a.x()) - quad(b.x()), quad(a.y()) - quad(b.y()), quad(a.z()) - quad(b.z())};
}
quad qdot(const QVec& a, const QVec& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
quad qclamp(quad x) { return x < 0 ? quad(0) : (x > 1 ? quad(1) : x); }

double reference_distance(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0, const Vector3d& q1) {
  const QVec d1 = qsub(p1, p0), d2 = qsub(q1, q0), r = qsub(p0, q0);
  const quad a = qdot(d1, d1), e = qdot(d2, d2), b = qdot(d1, d2), c = qdot(d1, r), f = qdot(d2, r);
  auto value = [&](quad s, quad t) {
    const QVec w{r.x + s * d1.x - t * d2.x, r.y + s * d1.y - t * d2.y, r.z + s * d1.z - t * d2.z};
    return qdot(w, w);
  };
  auto t_of_s = [&](quad s) { return e > 0 ? qclamp((b * s + f) / e) : quad(0); };
  auto s_of_t = [&](quad t) { return a > 0 ? qclamp((b * t - c) / a) : quad(0); };
  quad best = value(0, t_of_s(0));
  auto consider = [&](quad s, quad t) {
    const quad v = value(s, t);
    if (v < best) best = v;
  };
  consider(1, t_of_s(1));
  consider(s_of_t(0), 0);
  consider(s_of_t(1), 1);
  const quad det = a * e - b * b;
  if (det > 0) {
    const quad s = (b * f - c * e) / det, t = (a * f - b * c) / det;
    if (s >= 0 && s <= 1 && t >= 0 && t <= 1) consider(s, t);
  }
  return std::sqrt(static_cast<double>(best));
}

double problem_scale(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0, const Vector3d& q1) {
  return std::max({(p1 - p0).norm(), (q1 - q0).norm(), (q0 - p0).norm(), 1e-300});
}

Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Vector3d v(n(rng), n(rng), n(rng));
  return v.normalized();
}

struct Pair {
  Vector3d p0, p1, q0, q1;
};

// General random pairs: lengths log-uniform in [1 um, 10 m], placements at the same scale, some at a
// 1000 m offset, some degenerate or collinear.
Pair random_pair(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double length_a = std::pow(10.0, -6.0 + 7.0 * u(rng));
  const double length_b =
      u(rng) < 0.5 ? length_a * std::pow(10.0, -1.0 + 2.0 * u(rng)) : std::pow(10.0, -6.0 + 7.0 * u(rng));
  const double spread = std::max(length_a, length_b) * std::pow(10.0, -1.0 + 2.0 * u(rng));
  Vector3d origin = Vector3d::Zero();
  if (u(rng) < 0.3) origin = Vector3d(1000.0, -1000.0, 1000.0) + random_unit(rng);
  Pair p;
  p.p0 = origin + spread * u(rng) * random_unit(rng);
  p.p1 = p.p0 + length_a * random_unit(rng);
  p.q0 = origin + spread * u(rng) * random_unit(rng);
  p.q1 = p.q0 + length_b * random_unit(rng);
  const double kind = u(rng);
  if (kind < 0.02)
    p.p1 = p.p0;  // point vs segment
  else if (kind < 0.03)
    p.q1 = p.q0, p.p1 = p.p0;  // point vs point
  else if (kind < 0.06) {      // collinear
    const Vector3d dir = (p.p1 - p.p0) / length_a;
    p.q0 = p.p0 + (u(rng) * 3.0 - 1.0) * length_a * dir;
    p.q1 = p.q0 + (u(rng) * 2.0 - 1.0) * length_b * dir;
  }
  return p;
}

// Adversarial: nearly parallel at angle theta, crossing or nearly crossing, overlapping or not.
Pair near_parallel_pair(std::mt19937_64& rng, double theta) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double length_a = std::pow(10.0, -6.0 + 7.0 * u(rng));
  const double length_b = length_a * std::pow(10.0, -1.0 + 2.0 * u(rng));
  const Vector3d dir_a = random_unit(rng);
  Vector3d axis = dir_a.cross(random_unit(rng)).normalized();
  const Vector3d dir_b = Eigen::AngleAxisd(theta, axis) * dir_a;
  Vector3d origin = Vector3d::Zero();
  if (u(rng) < 0.5) origin = Vector3d(1000.0, -1000.0, 1000.0) + random_unit(rng);
  Pair p;
  p.p0 = origin + length_a * u(rng) * random_unit(rng);
  p.p1 = p.p0 + length_a * dir_a;
  const Vector3d through = p.p0 + (u(rng) * 1.4 - 0.2) * length_a * dir_a;
  const double normal_offset = u(rng) < 0.5 ? 0.0 : length_a * std::pow(10.0, -12.0 + 11.0 * u(rng));
  const Vector3d normal = ssvplan::internal::any_orthogonal(dir_a);
  p.q0 = through + normal_offset * normal - u(rng) * length_b * dir_b;
  p.q1 = p.q0 + length_b * dir_b;
  if (u(rng) < 0.5) std::swap(p.q0, p.q1);
  return p;
}

struct ErrorStats {
  std::size_t count = 0;
  std::size_t above_1e12 = 0;
  double worst = 0.0;
  void add(double relative_error) {
    ++count;
    if (relative_error > 1e-12) ++above_1e12;
    worst = std::max(worst, relative_error);
  }
};

double relative_error(const Pair& p) {
  const double ours = segment_distance(p.p0, p.p1, p.q0, p.q1).distance;
  const double ref = reference_distance(p.p0, p.p1, p.q0, p.q1);
  return std::abs(ours - ref) / problem_scale(p.p0, p.p1, p.q0, p.q1);
}

TEST(SegmentDistance, MatchesQuadPrecisionReferenceOnRandomPairs) {
  std::mt19937_64 rng(20261212);
  ErrorStats stats;
  for (int i = 0; i < 100000; ++i) stats.add(relative_error(random_pair(rng)));
  std::printf("random: %zu cases, %zu above 1e-12, worst %.3g (relative to scale)\n", stats.count, stats.above_1e12,
              stats.worst);
  EXPECT_LE(static_cast<double>(stats.above_1e12), 0.001 * static_cast<double>(stats.count));
  EXPECT_LE(stats.worst, 1e-9);
}

TEST(SegmentDistance, MatchesQuadPrecisionReferenceNearlyParallel) {
  std::mt19937_64 rng(7);
  ErrorStats stats;
  for (int exponent = -12; exponent <= -3; ++exponent) {
    for (double mantissa : {1.0, 3.0}) {
      for (int i = 0; i < 2000; ++i)
        stats.add(relative_error(near_parallel_pair(rng, mantissa * std::pow(10.0, exponent))));
    }
  }
  for (int i = 0; i < 2000; ++i) stats.add(relative_error(near_parallel_pair(rng, 0.0)));
  std::printf("nearly parallel: %zu cases, %zu above 1e-12, worst %.3g (relative to scale)\n", stats.count,
              stats.above_1e12, stats.worst);
  EXPECT_LE(static_cast<double>(stats.above_1e12), 0.001 * static_cast<double>(stats.count));
  EXPECT_LE(stats.worst, 1e-9);
}

TEST(SegmentDistance, SymmetricUnderSwapAndReversal) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 20000; ++i) {
    const Pair p = i % 2 ? random_pair(rng) : near_parallel_pair(rng, std::pow(10.0, -(i % 12) - 1.0));
    const double scale = problem_scale(p.p0, p.p1, p.q0, p.q1);
    const double d = segment_distance(p.p0, p.p1, p.q0, p.q1).distance;
    EXPECT_NEAR(segment_distance(p.q0, p.q1, p.p0, p.p1).distance, d, 1e-12 * scale);
    EXPECT_NEAR(segment_distance(p.p1, p.p0, p.q0, p.q1).distance, d, 1e-12 * scale);
    EXPECT_NEAR(segment_distance(p.p0, p.p1, p.q1, p.q0).distance, d, 1e-12 * scale);
  }
}

TEST(SegmentDistance, InvariantUnderRigidMotion) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 20000; ++i) {
    const Pair p = random_pair(rng);
    const double scale = problem_scale(p.p0, p.p1, p.q0, p.q1);
    const Eigen::Quaterniond rotation = Eigen::Quaterniond::UnitRandom();
    const Vector3d shift(u(rng), u(rng), u(rng));
    auto move = [&](const Vector3d& x) -> Vector3d { return rotation * x + shift; };
    const double d = segment_distance(p.p0, p.p1, p.q0, p.q1).distance;
    const double moved = segment_distance(move(p.p0), move(p.p1), move(p.q0), move(p.q1)).distance;
    // Rotating and shifting rounds the inputs at the level of their magnitude.
    const double magnitude = std::max({p.p0.norm(), p.q0.norm(), 1.0});
    EXPECT_NEAR(moved, d, 1e-12 * scale + 1e-14 * magnitude);
  }
}

TEST(SegmentDistance, NeverLargerThanAnySampledPointPair) {
  std::mt19937_64 rng(17);
  for (int i = 0; i < 2000; ++i) {
    const Pair p = random_pair(rng);
    const double scale = problem_scale(p.p0, p.p1, p.q0, p.q1);
    const double d = segment_distance(p.p0, p.p1, p.q0, p.q1).distance;
    double sampled = std::numeric_limits<double>::infinity();
    for (int a = 0; a <= 40; ++a) {
      for (int b = 0; b <= 40; ++b) {
        const Vector3d x = p.p0 + (a / 40.0) * (p.p1 - p.p0);
        const Vector3d y = p.q0 + (b / 40.0) * (p.q1 - p.q0);
        sampled = std::min(sampled, (x - y).norm());
      }
    }
    EXPECT_LE(d, sampled + 1e-12 * scale);
  }
}

// ---------------------------------------------------------------------------------------------------
TEST(Capsule, ClearanceIsSignedAndDirectionPointsFromBToA) {
  const ssvplan::Capsule a{{0, 0, 0}, {1, 0, 0}, 0.2};
  const ssvplan::Capsule b{{0.5, 1, 0}, {0.5, 2, 0}, 0.3};
  const auto r = ssvplan::capsule_clearance(a, b);
  EXPECT_NEAR(r.clearance, 0.5, 1e-15);
  EXPECT_NEAR((r.direction - Vector3d(0, -1, 0)).norm(), 0.0, 1e-15);
  const ssvplan::Capsule c{{0.5, 0.4, 0}, {0.5, 2, 0}, 0.3};
  EXPECT_NEAR(ssvplan::capsule_clearance(a, c).clearance, -0.1, 1e-15);
}

TEST(Capsule, DirectionIsFiniteWhenAxesMeet) {
  // Crossing axes: the common normal, oriented from b's midpoint towards a's.
  const ssvplan::Capsule a{{-1, 0, 0.0}, {1, 0, 0.0}, 0.1};
  const ssvplan::Capsule b{{0, -1, 0.0}, {0, 1, 0.0}, 0.1};
  const auto r = ssvplan::capsule_clearance(a, b);
  EXPECT_NEAR(r.clearance, -0.2, 1e-15);
  EXPECT_TRUE(r.direction.allFinite());
  EXPECT_NEAR(r.direction.norm(), 1.0, 1e-15);
  EXPECT_NEAR(std::abs(r.direction.z()), 1.0, 1e-15);
  // Collinear overlapping axes and coincident points: still a unit vector.
  const ssvplan::Capsule c{{0.5, 0, 0}, {2, 0, 0}, 0.1};
  const auto rc = ssvplan::capsule_clearance(a, c);
  EXPECT_TRUE(rc.direction.allFinite());
  EXPECT_NEAR(rc.direction.norm(), 1.0, 1e-15);
  EXPECT_NEAR(rc.direction.dot(Vector3d::UnitX()), 0.0, 1e-15);
  const ssvplan::Capsule p{{0.3, 0.2, 0.1}, {0.3, 0.2, 0.1}, 0.1};
  const auto rp = ssvplan::capsule_clearance(p, p);
  EXPECT_TRUE(rp.direction.allFinite());
  EXPECT_NEAR(rp.direction.norm(), 1.0, 1e-15);
}

TEST(Capsule, BatchFindsTheBruteForceMinimum) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    std::array<ssvplan::Capsule, 6> a, b;
    for (auto& c : a) c = {Vector3d(u(rng), u(rng), u(rng)), Vector3d(u(rng), u(rng), u(rng)), 0.1 + 0.1 * u(rng)};
    for (auto& c : b)
      c = {Vector3d(u(rng), u(rng), u(rng)) + Vector3d(1.5, 0, 0),
           Vector3d(u(rng), u(rng), u(rng)) + Vector3d(1.5, 0, 0), 0.1 + 0.1 * u(rng)};
    ssvplan::ClearanceResult r;
    std::array<double, 36> pairs{};
    ASSERT_EQ(ssvplan::min_clearance(a, b, r, pairs.data()), ssvplan::Result::Ok);
    double brute = std::numeric_limits<double>::infinity();
    int bi = -1, bj = -1;
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j) {
        const double c = ssvplan::capsule_clearance(a[i], b[j]).clearance;
        EXPECT_EQ(pairs[i * 6 + j], c);
        if (c < brute) brute = c, bi = i, bj = j;
      }
    EXPECT_EQ(r.clearance, brute);
    EXPECT_EQ(r.index_a, bi);
    EXPECT_EQ(r.index_b, bj);
    // Without the per-pair output the bounding-sphere culling is active: same minimum.
    ssvplan::ClearanceResult culled;
    ASSERT_EQ(ssvplan::min_clearance(a, b, culled), ssvplan::Result::Ok);
    EXPECT_NEAR(culled.clearance, brute, 1e-15);
    EXPECT_EQ(culled.index_a, bi);
    EXPECT_EQ(culled.index_b, bj);
    EXPECT_NEAR(r.direction.norm(), 1.0, 1e-12);
    EXPECT_NEAR((r.point_a - r.point_b).norm() - a[bi].radius - b[bj].radius, r.clearance, 1e-12);
  }
}

TEST(Capsule, BatchRejectsBadInputAndLeavesResultUntouched) {
  std::array<ssvplan::Capsule, 2> a{{{{0, 0, 0}, {1, 0, 0}, 0.0}, {{0, 0, 1}, {1, 0, 1}, 0.0}}};
  std::array<ssvplan::Capsule, 2> b{{{{0, 2, 0}, {1, 2, 0}, 0.1}, {{0, 3, 0}, {1, 3, 0}, 0.1}}};
  ssvplan::ClearanceResult r;
  r.clearance = 42.0;
  b[1].radius = -0.1;
  EXPECT_EQ(ssvplan::min_clearance(a, b, r), ssvplan::Result::ErrorInvalidInput);
  b[1].radius = 0.1;
  a[0].p0.x() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(ssvplan::min_clearance(a, b, r), ssvplan::Result::ErrorInvalidInput);
  a[0].p0.x() = 0.0;
  EXPECT_EQ(ssvplan::min_clearance(a.data(), 0, b.data(), 2, r), ssvplan::Result::ErrorEmptyInput);
  EXPECT_EQ(ssvplan::min_clearance(nullptr, 2, b.data(), 2, r), ssvplan::Result::ErrorInvalidInput);
  EXPECT_EQ(r.clearance, 42.0);
  EXPECT_EQ(ssvplan::min_clearance(a, b, r), ssvplan::Result::Ok);
  EXPECT_NEAR(r.clearance, 1.9, 1e-15);
}

}  // namespace

// The batch kernel runs set b in blocks of lanes (structure of arrays) with a scalar fallback for
// points and nearly parallel axes: every size from 1 to 11 (partial and several blocks), with such
// capsules mixed in, must give bit for bit the pairwise capsule_clearance values and the first
// minimum in row-major order, with and without the per-pair output.
TEST(Capsule, BatchEqualsPairwiseBruteForceOnSeededRandomSets) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> size(1, 11);
  std::uniform_int_distribution<int> kind(0, 9);
  auto random_capsule = [&](double shift) {
    const Vector3d p0(u(rng) + shift, u(rng), u(rng));
    Vector3d p1(u(rng) + shift, u(rng), u(rng));
    const int k = kind(rng);
    if (k == 0) p1 = p0;                                                      // a sphere
    if (k == 1) p1 = p0 + Vector3d(1, 0, 0) + 1e-7 * Vector3d(0, u(rng), 0);  // nearly parallel to others
    if (k == 2) p1 = p0 + Vector3d(1, 0, 0);                                  // exactly parallel to others
    return ssvplan::Capsule{p0, p1, 0.05 + 0.05 * u(rng)};
  };
  for (int trial = 0; trial < 5000; ++trial) {
    const int na = size(rng);
    const int nb = size(rng);
    const double shift = trial % 3 == 0 ? 0.0 : 1.0 + 2.0 * (u(rng) + 1.0);  // overlapping or apart
    std::vector<ssvplan::Capsule> a, b;
    for (int i = 0; i < na; ++i) a.push_back(random_capsule(0.0));
    for (int j = 0; j < nb; ++j) b.push_back(random_capsule(shift));
    if (trial % 7 == 0) b[static_cast<std::size_t>(nb - 1)] = a[0];  // an exact tie across blocks
    std::vector<double> pairs(static_cast<std::size_t>(na * nb), -1.0);
    ssvplan::ClearanceResult with_pairs, culled;
    ASSERT_EQ(ssvplan::min_clearance(a, b, with_pairs, pairs.data()), ssvplan::Result::Ok);
    ASSERT_EQ(ssvplan::min_clearance(a, b, culled), ssvplan::Result::Ok);
    double brute = std::numeric_limits<double>::infinity();
    int bi = -1, bj = -1;
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb; ++j) {
        const double c = ssvplan::capsule_clearance(a[i], b[j]).clearance;
        ASSERT_EQ(pairs[static_cast<std::size_t>(i * nb + j)], c) << "trial " << trial << " pair " << i << ", " << j;
        if (c < brute) brute = c, bi = i, bj = j;
      }
    const ssvplan::ClearanceResult expected = ssvplan::capsule_clearance(a[bi], b[bj]);
    for (const ssvplan::ClearanceResult* r : {&with_pairs, &culled}) {
      ASSERT_EQ(r->index_a, bi) << "trial " << trial;
      ASSERT_EQ(r->index_b, bj) << "trial " << trial;
      EXPECT_EQ(r->clearance, expected.clearance);
      EXPECT_EQ(r->distance, expected.distance);
      EXPECT_EQ(r->s, expected.s);
      EXPECT_EQ(r->t, expected.t);
      EXPECT_EQ(r->point_a, expected.point_a);
      EXPECT_EQ(r->point_b, expected.point_b);
      EXPECT_EQ(r->direction, expected.direction);
    }
  }
}

// The distance-only kernels share the arithmetic of the full queries: the same bits on the general and
// the nearly parallel random pairs, and hence the same agreement with the quad-precision reference
// (checked here on the value kernel itself, so that the test fails if the two ever drift apart).
TEST(SegmentDistance, ValueKernelEqualsFullQueryAndMatchesReference) {
  std::mt19937_64 rng(20261216);
  ErrorStats stats;
  for (int i = 0; i < 40000; ++i) {
    const Pair p = i % 2 ? random_pair(rng) : near_parallel_pair(rng, std::pow(10.0, -(i % 12) - 1.0));
    const double value = ssvplan::segment_distance_value(p.p0, p.p1, p.q0, p.q1);
    ASSERT_EQ(value, segment_distance(p.p0, p.p1, p.q0, p.q1).distance) << "case " << i;
    stats.add(std::abs(value - reference_distance(p.p0, p.p1, p.q0, p.q1)) / problem_scale(p.p0, p.p1, p.q0, p.q1));
  }
  std::printf("value kernel: %zu cases, %zu above 1e-12, worst %.3g (relative to scale)\n", stats.count,
              stats.above_1e12, stats.worst);
  EXPECT_LE(static_cast<double>(stats.above_1e12), 0.001 * static_cast<double>(stats.count));
  EXPECT_LE(stats.worst, 1e-9);
  for (const ExactCase& c : exact_cases())
    EXPECT_NEAR(ssvplan::segment_distance_value(c.p0, c.p1, c.q0, c.q1), c.distance, 1e-15) << c.name;
}

TEST(Capsule, ClearanceValueEqualsFullQuery) {
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 20000; ++i) {
    const Pair p = i % 2 ? random_pair(rng) : near_parallel_pair(rng, std::pow(10.0, -(i % 12) - 1.0));
    const ssvplan::Capsule a{p.p0, p.p1, 0.1 * (u(rng) + 1.0)};
    const ssvplan::Capsule b{p.q0, p.q1, 0.1 * (u(rng) + 1.0)};
    ASSERT_EQ(ssvplan::capsule_clearance_value(a, b), ssvplan::capsule_clearance(a, b).clearance) << "case " << i;
  }
}

// Branch and bound against brute force on sets of 1 to 20 capsules (beyond the 16 kept in stack buffers,
// where the bound is formed per pair), mixing spheres, parallel axes, exact ties and touching capsules:
// min_clearance and min_clearance_value give the brute-force minimum bit for bit, and the first pair
// that attains it in row-major order.
TEST(Capsule, BranchAndBoundEqualsBruteForceUpToLargeSets) {
  std::mt19937_64 rng(20261216);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> size(1, 20);
  std::uniform_int_distribution<int> kind(0, 9);
  auto random_capsule = [&](double shift) {
    const Vector3d p0(u(rng) + shift, u(rng), u(rng));
    Vector3d p1(u(rng) + shift, u(rng), u(rng));
    const int k = kind(rng);
    if (k == 0) p1 = p0;
    if (k == 1) p1 = p0 + Vector3d(1, 0, 0);
    return ssvplan::Capsule{p0, p1, k == 2 ? 0.0 : 0.05 + 0.05 * u(rng)};
  };
  int evaluated_sets = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const int na = size(rng);
    const int nb = size(rng);
    const double shift = trial % 3 == 0 ? 0.0 : 1.0 + 2.0 * (u(rng) + 1.0);
    std::vector<ssvplan::Capsule> a, b;
    for (int i = 0; i < na; ++i) a.push_back(random_capsule(0.0));
    for (int j = 0; j < nb; ++j) b.push_back(random_capsule(shift));
    if (trial % 5 == 0) b[static_cast<std::size_t>(nb - 1)] = b[0];  // a tie within set b
    if (trial % 7 == 0) {
      // Two collinear pairs with the same clearance, where the bound equals the clearance: the later pair
      // in row-major order has the closer centres and is evaluated first, so the earlier one, which the
      // brute force returns, is found only if a bound equal to the best so far is not skipped.
      const Vector3d x(100.0, 0.0, 0.0);
      a[0] = {x - Vector3d(0.5, 0, 0), x, 0.5};
      b[0] = {x + Vector3d(0.3, 0, 0), x + Vector3d(0.8, 0, 0), 0.5};
      b.push_back({x + Vector3d(0.3, 0, 0), x + Vector3d(0.4, 0, 0), 0.5});
    }
    const int nb_all = static_cast<int>(b.size());
    double brute = std::numeric_limits<double>::infinity();
    int bi = -1, bj = -1;
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb_all; ++j) {
        const double c = ssvplan::capsule_clearance(a[i], b[j]).clearance;
        if (c < brute) brute = c, bi = i, bj = j;
      }
    ssvplan::ClearanceResult r;
    double value = 0.0;
    ASSERT_EQ(ssvplan::min_clearance(a, b, r), ssvplan::Result::Ok);
    ASSERT_EQ(ssvplan::min_clearance_value(a, b, value), ssvplan::Result::Ok);
    ASSERT_EQ(r.clearance, brute) << "trial " << trial;
    ASSERT_EQ(value, brute) << "trial " << trial;
    ASSERT_EQ(r.index_a, bi) << "trial " << trial;
    ASSERT_EQ(r.index_b, bj) << "trial " << trial;
    const ssvplan::ClearanceResult expected = ssvplan::capsule_clearance(a[bi], b[bj]);
    EXPECT_EQ(r.distance, expected.distance);
    EXPECT_EQ(r.point_a, expected.point_a);
    EXPECT_EQ(r.point_b, expected.point_b);
    EXPECT_EQ(r.direction, expected.direction);
    evaluated_sets += na > 16 || nb_all > 16;
  }
  EXPECT_GT(evaluated_sets, 500);  // the unbuffered path ran
}

// The set queries check buffered sets while they fill their buffers, a packet of two capsules at a
// time: every capsule of sets of 1 to 5 (odd sizes end in a half packet), every field, every kind of
// bad value is refused, with is_valid() as the reference, and the values at the edge of valid pass.
TEST(Capsule, SetQueriesCheckEveryFieldOfEveryCapsule) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  const double top = ssvplan::kMaxCoordinate;
  const double below = std::nextafter(top, 0.0);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto random_set = [&](std::size_t n) {
    std::vector<ssvplan::Capsule> set(n);
    for (auto& c : set) c = {{u(rng), u(rng), u(rng)}, {u(rng), u(rng), 2.0 + u(rng)}, 0.1 + 0.05 * u(rng)};
    return set;
  };
  int refused = 0;
  for (std::size_t na = 1; na <= 5; ++na) {
    for (std::size_t nb = 1; nb <= 5; ++nb) {
      const std::vector<ssvplan::Capsule> a = random_set(na);
      const std::vector<ssvplan::Capsule> b = random_set(nb);
      for (int side = 0; side < 2; ++side) {
        const std::size_t n = side == 0 ? na : nb;
        for (std::size_t k = 0; k < n; ++k) {
          for (int field = 0; field < 7; ++field) {
            for (double value : {nan, inf, -inf, top, -top, 1e300, -0.1, below, -below, 0.0, -0.0}) {
              std::vector<ssvplan::Capsule> sa = a;
              std::vector<ssvplan::Capsule> sb = b;
              ssvplan::Capsule& c = side == 0 ? sa[k] : sb[k];
              if (field < 3) c.p0[field] = value;
              if (field >= 3 && field < 6) c.p1[field - 3] = value;
              if (field == 6) c.radius = value;
              const ssvplan::Result expected =
                  ssvplan::is_valid(c) ? ssvplan::Result::Ok : ssvplan::Result::ErrorInvalidInput;
              ssvplan::ClearanceResult r;
              r.clearance = 42.0;
              double clearance = 42.0;
              EXPECT_EQ(ssvplan::min_clearance(sa, sb, r), expected) << na << " x " << nb << " " << k << " " << field;
              EXPECT_EQ(ssvplan::min_clearance_value(sa, sb, clearance), expected) << na << " x " << nb;
              EXPECT_EQ(ssvplan::min_clearance_value(sa, sb, clearance, 0.5), expected) << na << " x " << nb;
              if (expected != ssvplan::Result::Ok) {
                EXPECT_EQ(r.clearance, 42.0);
                EXPECT_EQ(clearance, 42.0);
                ++refused;
              }
            }
          }
        }
      }
    }
  }
  EXPECT_GT(refused, 5000);  // nan, inf, -inf, top, -top, 1e300 in every field, -0.1 as a radius
}

TEST(Capsule, ValueBatchRejectsBadInputAndLeavesResultUntouched) {
  std::array<ssvplan::Capsule, 2> a{{{{0, 0, 0}, {1, 0, 0}, 0.0}, {{0, 0, 1}, {1, 0, 1}, 0.0}}};
  std::array<ssvplan::Capsule, 2> b{{{{0, 2, 0}, {1, 2, 0}, 0.1}, {{0, 3, 0}, {1, 3, 0}, 0.1}}};
  double clearance = 42.0;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int field = 0; field < 7; ++field) {
    for (double bad : {nan, inf, -inf}) {
      auto broken = b;
      if (field < 3) broken[1].p0[field] = bad;
      if (field >= 3 && field < 6) broken[1].p1[field - 3] = bad;
      if (field == 6) broken[1].radius = bad;
      EXPECT_EQ(ssvplan::min_clearance_value(a, broken, clearance), ssvplan::Result::ErrorInvalidInput) << field;
      ssvplan::ClearanceResult r;
      EXPECT_EQ(ssvplan::min_clearance(broken, a, r), ssvplan::Result::ErrorInvalidInput) << field;
    }
  }
  b[1].radius = -0.1;
  EXPECT_EQ(ssvplan::min_clearance_value(a, b, clearance), ssvplan::Result::ErrorInvalidInput);
  b[1].radius = 0.1;
  EXPECT_EQ(ssvplan::min_clearance_value(a.data(), 0, b.data(), 2, clearance), ssvplan::Result::ErrorEmptyInput);
  EXPECT_EQ(ssvplan::min_clearance_value(nullptr, 2, b.data(), 2, clearance), ssvplan::Result::ErrorInvalidInput);
  EXPECT_EQ(clearance, 42.0);
  // Beyond kMaxCoordinate a coordinate or a radius is invalid: from about 1e76 on, the query's products
  // overflow and two overlapping capsules read as infinitely far apart.
  for (double big : {ssvplan::kMaxCoordinate, 1.01 * ssvplan::kMaxCoordinate, 1e77, 1e308}) {
    std::array<ssvplan::Capsule, 1> far{{{{big, 0, 0}, {big, 1, 0}, 0.1}}};
    EXPECT_EQ(ssvplan::min_clearance_value(far, far, clearance), ssvplan::Result::ErrorInvalidInput) << big;
    ssvplan::ClearanceResult r;
    EXPECT_EQ(ssvplan::min_clearance(far, b, r), ssvplan::Result::ErrorInvalidInput) << big;
    far[0] = {{0, 0, 0}, {1, 0, 0}, big};
    EXPECT_EQ(ssvplan::min_clearance_value(b, far, clearance), ssvplan::Result::ErrorInvalidInput) << big;
    EXPECT_FALSE(ssvplan::is_valid(far[0]));
  }
  EXPECT_EQ(clearance, 42.0);
  // Near the bound: parallel capsules 1e29 long, 1e28 apart, 1e30 from the origin; and just below it.
  const double edge = 1e30;
  const std::array<ssvplan::Capsule, 1> below{{{{std::nextafter(ssvplan::kMaxCoordinate, 0.0), 0, 0},
                                                {0, -std::nextafter(ssvplan::kMaxCoordinate, 0.0), 0},
                                                std::nextafter(ssvplan::kMaxCoordinate, 0.0)}}};
  EXPECT_TRUE(ssvplan::is_valid(below[0]));
  EXPECT_EQ(ssvplan::min_clearance_value(below, b, clearance), ssvplan::Result::Ok);
  std::array<ssvplan::Capsule, 2> edge_a{{{{edge, 0, 0}, {edge, 1e29, 0}, 0.0}, {{edge, 0, 1e29}, {edge, 0, 0}, 0.0}}};
  std::array<ssvplan::Capsule, 2> edge_b{
      {{{edge - 1e28, 0, 0}, {edge - 1e28, 1e29, 0}, 1e27}, {{0, 0, 0}, {0, 0, 1}, 0.0}}};
  EXPECT_EQ(ssvplan::min_clearance_value(edge_a, edge_b, clearance), ssvplan::Result::Ok);
  EXPECT_NEAR(clearance, 0.9e28, 1e16);
  EXPECT_EQ(ssvplan::min_clearance_value(a, b, clearance), ssvplan::Result::Ok);
  EXPECT_NEAR(clearance, 1.9, 1e-15);
}

// The packed culling (buffered sets with more than 16 pairs) against the brute force over pairs with
// the scalar query, bit for bit (value, first pair in row-major order, points, direction), and its
// minimum against the quad-precision reference. Sets of 5 to 16 capsules mix zero-length axes, exactly
// and nearly parallel axes, capsules that touch exactly (clearance 0), overlapping and separated sets,
// and exact ties across the sets.
TEST(Capsule, PackedCullingEqualsBruteForceAndQuadReference) {
  std::mt19937_64 rng(20261217);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> size(5, 16);
  std::uniform_int_distribution<int> kind(0, 9);
  auto random_capsule = [&](double shift) {
    const Vector3d p0(u(rng) + shift, u(rng), u(rng));
    Vector3d p1(u(rng) + shift, u(rng), u(rng));
    const int k = kind(rng);
    if (k == 0) p1 = p0;                                                      // a sphere
    if (k == 1) p1 = p0 + Vector3d(1, 0, 0);                                  // exactly parallel to others
    if (k == 2) p1 = p0 + Vector3d(1, 0, 0) + 1e-9 * Vector3d(0, u(rng), 0);  // nearly parallel
    return ssvplan::Capsule{p0, p1, k == 3 ? 0.0 : 0.05 + 0.05 * u(rng)};
  };
  double worst = 0.0;
  for (int trial = 0; trial < 3000; ++trial) {
    const int na = size(rng);
    const int nb = size(rng);
    const double shift = trial % 3 == 0 ? 0.0 : 1.0 + 2.0 * (u(rng) + 1.0);
    std::vector<ssvplan::Capsule> a, b;
    for (int i = 0; i < na; ++i) a.push_back(random_capsule(0.0));
    for (int j = 0; j < nb; ++j) b.push_back(random_capsule(shift));
    if (trial % 4 == 1) {
      // Touching exactly: parallel axes 0.5 apart with radii 0.25 each (all exact in binary).
      const Vector3d x(shift, 5.0, 0.0);
      a[static_cast<std::size_t>(na - 1)] = {x, x + Vector3d(1, 0, 0), 0.25};
      b[0] = {x + Vector3d(0.5, 0.5, 0), x + Vector3d(2, 0.5, 0), 0.25};
    }
    if (trial % 5 == 2) b[static_cast<std::size_t>(nb - 1)] = a[0];  // a tie with another pair
    double brute = std::numeric_limits<double>::infinity();
    int bi = -1, bj = -1;
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb; ++j) {
        const double c = ssvplan::capsule_clearance(a[i], b[j]).clearance;
        if (c < brute) brute = c, bi = i, bj = j;
      }
    ssvplan::ClearanceResult r;
    double value = 0.0;
    ASSERT_EQ(ssvplan::min_clearance(a, b, r), ssvplan::Result::Ok);
    ASSERT_EQ(ssvplan::min_clearance_value(a, b, value), ssvplan::Result::Ok);
    ASSERT_EQ(r.clearance, brute) << "trial " << trial;
    ASSERT_EQ(value, brute) << "trial " << trial;
    ASSERT_EQ(r.index_a, bi) << "trial " << trial;
    ASSERT_EQ(r.index_b, bj) << "trial " << trial;
    const ssvplan::ClearanceResult expected = ssvplan::capsule_clearance(a[bi], b[bj]);
    EXPECT_EQ(r.distance, expected.distance);
    EXPECT_EQ(r.s, expected.s);
    EXPECT_EQ(r.t, expected.t);
    EXPECT_EQ(r.point_a, expected.point_a);
    EXPECT_EQ(r.point_b, expected.point_b);
    EXPECT_EQ(r.direction, expected.direction);
    if (trial % 4 == 1) {
      EXPECT_LE(brute, 0.0) << "trial " << trial;  // the touching pair (or a closer one)
    }
    // The set minimum against the reference minimum over all pairs (distances from __float128).
    double reference = std::numeric_limits<double>::infinity();
    for (int i = 0; i < na; ++i)
      for (int j = 0; j < nb; ++j)
        reference =
            std::min(reference, reference_distance(a[i].p0, a[i].p1, b[j].p0, b[j].p1) - a[i].radius - b[j].radius);
    worst = std::max(worst, std::abs(value - reference));
  }
  std::printf("packed culling: worst |set minimum - reference| %.3g m\n", worst);
  EXPECT_LE(worst, 1e-12);
}

namespace {

/// The projected bound of pair (a, b) against `best`, formed as the search forms it.
/// The sphere bound and the projected bound of pair (a, b) against `best`, formed as the search forms them.
bool sphere_bound_exceeds(const ssvplan::Capsule& a, const ssvplan::Capsule& b, double best) {
  const Vector3d d = 0.5 * (a.p0 + a.p1) - 0.5 * (b.p0 + b.p1);
  return ssvplan::internal::bound_exceeds(d.squaredNorm(), ssvplan::internal::reach(a) + ssvplan::internal::reach(b),
                                          best);
}

bool projected_bound_exceeds(const ssvplan::Capsule& a, const ssvplan::Capsule& b, double best) {
  using ssvplan::internal::coordinate_slack;
  using ssvplan::internal::reach;
  const Vector3d d = 0.5 * (a.p0 + a.p1) - 0.5 * (b.p0 + b.p1);
  return ssvplan::internal::projected_exceeds(d, d.squaredNorm(), 0.5 * (a.p1 - a.p0), 0.5 * (b.p1 - b.p0),
                                              a.radius + b.radius, reach(a) + reach(b),
                                              coordinate_slack(a) + coordinate_slack(b), best);
}

}  // namespace

// The projected bound (the gap of the two capsules' projections onto their centre line) and the sphere
// bound are lower bounds: neither exceeds the pair's clearance from the quad-precision reference, nor the
// computed one, on random and nearly parallel pairs near the origin and 1000 m from it, down to 1e-6 m
// long axes (where the coordinates' rounding is larger than the pair's own).
TEST(Capsule, ProjectedBoundNeverExceedsTheClearance) {
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int tight = 0;
  for (int i = 0; i < 40000; ++i) {
    const Pair p = i % 2 ? random_pair(rng) : near_parallel_pair(rng, std::pow(10.0, -(i % 12) - 1.0));
    const double scale = (p.p1 - p.p0).norm() + (p.q1 - p.q0).norm();
    const ssvplan::Capsule a{p.p0, p.p1, i % 3 == 0 ? 0.0 : 0.2 * scale * u(rng)};
    const ssvplan::Capsule b{p.q0, p.q1, i % 5 == 0 ? 0.0 : 0.2 * scale * u(rng)};
    const double computed = ssvplan::capsule_clearance_value(a, b);
    const double reference = reference_distance(p.p0, p.p1, p.q0, p.q1) - a.radius - b.radius;
    ASSERT_FALSE(projected_bound_exceeds(a, b, computed)) << "case " << i;
    ASSERT_FALSE(projected_bound_exceeds(a, b, reference)) << "case " << i;
    ASSERT_FALSE(sphere_bound_exceeds(a, b, computed)) << "case " << i;
    ASSERT_FALSE(sphere_bound_exceeds(a, b, reference)) << "case " << i;
    tight += projected_bound_exceeds(a, b, computed - 1e-6 * scale);
  }
  // Parallel axes side by side, offset across them: the bound is the clearance itself (up to the slack).
  for (int i = 0; i < 1000; ++i) {
    const Vector3d axis = Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized();
    const Vector3d across = ssvplan::internal::any_orthogonal(axis);
    const Vector3d origin(100.0 * u(rng), -50.0 * u(rng), 3.0 * u(rng));
    const double gap = 0.01 + u(rng);
    const ssvplan::Capsule a{origin, origin + 0.4 * axis, 0.06};
    const ssvplan::Capsule b{origin + gap * across, origin + gap * across + 0.4 * axis, 0.05};
    const double clearance = ssvplan::capsule_clearance_value(a, b);
    EXPECT_FALSE(projected_bound_exceeds(a, b, clearance)) << "parallel " << i;
    EXPECT_TRUE(projected_bound_exceeds(a, b, clearance - 1e-6)) << "parallel " << i;
  }
  EXPECT_GT(tight, 1000);  // the bound is close to the clearance often enough to matter
}

// With a limit, min_clearance_value gives min(limit, the brute-force minimum) bit for bit, for limits
// below, at and above the minimum, on buffered, packed and unbuffered sets; a NaN limit is an error that
// leaves the result untouched.
TEST(Capsule, ValueBatchWithALimitIsTheMinimumBelowIt) {
  std::mt19937_64 rng(20261219);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_int_distribution<int> size(1, 20);
  for (int trial = 0; trial < 3000; ++trial) {
    const int na = size(rng);
    const int nb = size(rng);
    const double shift = trial % 3 == 0 ? 0.0 : 1.0 + 2.0 * (u(rng) + 1.0);
    std::vector<ssvplan::Capsule> a, b;
    for (int i = 0; i < na; ++i)
      a.push_back({Vector3d(u(rng), u(rng), u(rng)), Vector3d(u(rng), u(rng), u(rng)), 0.05 + 0.05 * u(rng)});
    for (int j = 0; j < nb; ++j)
      b.push_back(
          {Vector3d(u(rng) + shift, u(rng), u(rng)), Vector3d(u(rng) + shift, u(rng), u(rng)), 0.05 + 0.05 * u(rng)});
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& ca : a)
      for (const auto& cb : b) brute = std::min(brute, ssvplan::capsule_clearance_value(ca, cb));
    for (const double limit : {brute - 0.5, brute - 1e-12, brute, brute + 1e-12, brute + 0.3 * (u(rng) + 1.0),
                               std::numeric_limits<double>::infinity()}) {
      double value = 42.0;
      ASSERT_EQ(ssvplan::min_clearance_value(a, b, value, limit), ssvplan::Result::Ok);
      ASSERT_EQ(value, std::min(limit, brute)) << "trial " << trial << " limit " << limit;
    }
    double untouched = 42.0;
    ASSERT_EQ(ssvplan::min_clearance_value(a, b, untouched, std::numeric_limits<double>::quiet_NaN()),
              ssvplan::Result::ErrorInvalidInput);
    ASSERT_EQ(untouched, 42.0);
  }
}

// Two six-link arms side by side (parallel links a few centimetres apart, as in a crowded cell), turned
// and shifted at random: the search equals the brute force, with ties between equal links of the two arms.
TEST(Capsule, BranchAndBoundEqualsBruteForceOnParallelArms) {
  std::mt19937_64 rng(20261220);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Matrix3d turn =
        Eigen::AngleAxisd(6.3 * u(rng), Vector3d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5).normalized())
            .toRotationMatrix();
    const Vector3d origin(10.0 * u(rng), 10.0 * u(rng), u(rng));
    const double gap = trial % 4 == 0 ? 0.2 : 0.2 + 0.1 * u(rng);
    std::vector<ssvplan::Capsule> a, b;
    Vector3d joint = Vector3d::Zero();
    for (int k = 0; k < 7; ++k) {
      const Vector3d next = joint + Vector3d(0.1 + 0.3 * u(rng), 0.0, trial % 2 ? 0.0 : 0.05 * (u(rng) - 0.5));
      const double radius = k == 0 ? 0.0 : 0.04 + 0.04 * u(rng);
      a.push_back({origin + turn * joint, origin + turn * next, radius});
      b.push_back({origin + turn * (joint + Vector3d(0, gap, 0)), origin + turn * (next + Vector3d(0, gap, 0)),
                   trial % 4 == 0 ? radius : 0.04 + 0.04 * u(rng)});
      joint = next;
    }
    // Set b's first two links (14 pairs: the scalar culling) and all seven (49: the packed culling).
    for (const int nb : {2, 7}) {
      double brute = std::numeric_limits<double>::infinity();
      int bi = -1, bj = -1;
      for (int i = 0; i < 7; ++i)
        for (int j = 0; j < nb; ++j) {
          const double c = ssvplan::capsule_clearance(a[i], b[j]).clearance;
          if (c < brute) brute = c, bi = i, bj = j;
        }
      ssvplan::ClearanceResult r;
      ASSERT_EQ(ssvplan::min_clearance(a.data(), 7, b.data(), static_cast<std::size_t>(nb), r), ssvplan::Result::Ok);
      ASSERT_EQ(r.clearance, brute) << "trial " << trial << ", " << nb;
      ASSERT_EQ(r.index_a, bi) << "trial " << trial << ", " << nb;
      ASSERT_EQ(r.index_b, bj) << "trial " << trial << ", " << nb;
    }
  }
}
