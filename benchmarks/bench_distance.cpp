// ns per segment pair and per capsule batch, side by side with FCL's capsule-capsule distance on the
// same pairs and the same capsule sets (FCL has no set query: its figure is the loop over the pairs).
// The *Timed benchmarks time every call alone and report its mean, deviation, p99 and worst case.
//
//   cmake -S . -B build/bench -G Ninja -DSSVPLAN_BUILD_BENCHMARKS=ON && cmake --build build/bench
//   ./build/bench/benchmarks/bench_distance --benchmark_repetitions=3 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/distance.h>

#include "bench_support.hpp"
#include "ssvplan/capsule.hpp"

namespace {

constexpr std::size_t kPool = 1024;  // distinct inputs, cycled, so branch predictors see variety

ssvplan::Capsule random_capsule(std::mt19937_64& rng, double shift) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  const Eigen::Vector3d p0(u(rng) + shift, u(rng), u(rng));
  const Eigen::Vector3d p1 = p0 + 0.4 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  return {p0, p1, 0.05 + 0.1 * (u(rng) + 0.5)};
}

std::vector<std::pair<ssvplan::Capsule, ssvplan::Capsule>> pairs() {
  std::mt19937_64 rng(1);
  std::vector<std::pair<ssvplan::Capsule, ssvplan::Capsule>> out;
  for (std::size_t i = 0; i < kPool; ++i) out.emplace_back(random_capsule(rng, 0.0), random_capsule(rng, 0.6));
  return out;
}

void BM_SegmentDistance(benchmark::State& state) {
  const auto input = pairs();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = input[i++ & (kPool - 1)];
    benchmark::DoNotOptimize(ssvplan::segment_distance(a.p0, a.p1, b.p0, b.p1).distance);
  }
}
BENCHMARK(BM_SegmentDistance);

void BM_CapsuleClearance(benchmark::State& state) {
  const auto input = pairs();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = input[i++ & (kPool - 1)];
    benchmark::DoNotOptimize(ssvplan::capsule_clearance(a, b).clearance);
  }
}
BENCHMARK(BM_CapsuleClearance);

// Distance only (no closest points, no direction): the like-for-like row for BM_FclCapsuleDistanceOnly.
void BM_CapsuleClearanceValue(benchmark::State& state) {
  const auto input = pairs();
  std::size_t i = 0;
  for (auto _ : state) {
    const auto& [a, b] = input[i++ & (kPool - 1)];
    benchmark::DoNotOptimize(ssvplan::capsule_clearance_value(a, b));
  }
}
BENCHMARK(BM_CapsuleClearanceValue);

constexpr std::size_t kSets = 64;  // distinct set pairs, cycled

/// The capsule sets of the batch benchmarks, ours and FCL's: kSets pairs of an M-set and an N-set.
template <std::size_t M, std::size_t N>
std::pair<std::vector<std::array<ssvplan::Capsule, M>>, std::vector<std::array<ssvplan::Capsule, N>>> capsule_sets() {
  std::mt19937_64 rng(2);
  std::vector<std::array<ssvplan::Capsule, M>> as(kSets);
  std::vector<std::array<ssvplan::Capsule, N>> bs(kSets);
  for (auto& set : as)
    for (auto& c : set) c = random_capsule(rng, 0.0);
  for (auto& set : bs)
    for (auto& c : set) c = random_capsule(rng, 0.6);
  return {as, bs};
}

template <std::size_t M, std::size_t N>
void BM_MinClearanceBatch(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<M, N>();
  std::size_t i = 0;
  ssvplan::ClearanceResult result;
  for (auto _ : state) {
    const std::size_t k = i++ & (kSets - 1);
    benchmark::DoNotOptimize(ssvplan::min_clearance(as[k], bs[k], result));
    benchmark::DoNotOptimize(result.clearance);
  }
  state.counters["ns_per_pair"] = benchmark::Counter(static_cast<double>(state.iterations() * M * N),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MinClearanceBatch<1, 1>)->Name("BM_MinClearanceBatch/1x1");
BENCHMARK(BM_MinClearanceBatch<4, 4>)->Name("BM_MinClearanceBatch/4x4");
BENCHMARK(BM_MinClearanceBatch<6, 6>)->Name("BM_MinClearanceBatch/6x6");

// The set minimum only (min_clearance_value): like for like with BM_FclCapsuleSetsDistanceOnly.
template <std::size_t M, std::size_t N>
void BM_MinClearanceValueBatch(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<M, N>();
  std::size_t i = 0;
  double clearance = 0.0;
  for (auto _ : state) {
    const std::size_t k = i++ & (kSets - 1);
    benchmark::DoNotOptimize(ssvplan::min_clearance_value(as[k], bs[k], clearance));
    benchmark::DoNotOptimize(clearance);
  }
  state.counters["ns_per_pair"] = benchmark::Counter(static_cast<double>(state.iterations() * M * N),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MinClearanceValueBatch<4, 4>)->Name("BM_MinClearanceValueBatch/4x4");
BENCHMARK(BM_MinClearanceValueBatch<6, 6>)->Name("BM_MinClearanceValueBatch/6x6");

template <std::size_t M, std::size_t N>
void BM_MinClearanceBatchTimed(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<M, N>();
  std::size_t i = 0;
  ssvplan::ClearanceResult result;
  ssvplan_bench::CallTimer timer;
  for (auto _ : state) {
    const std::size_t k = i++ & (kSets - 1);
    timer.time([&] { benchmark::DoNotOptimize(ssvplan::min_clearance(as[k], bs[k], result)); });
  }
  timer.report(state);
}
BENCHMARK(BM_MinClearanceBatchTimed<4, 4>)->Name("BM_MinClearanceBatchTimed/4x4");

// FCL: a capsule is centred at the origin along z; place it with the transform of our segment.
fcl::Transform3d capsule_pose(const ssvplan::Capsule& c) {
  const Eigen::Vector3d axis = c.p1 - c.p0;
  fcl::Transform3d pose = fcl::Transform3d::Identity();
  pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  pose.translation() = 0.5 * (c.p0 + c.p1);
  return pose;
}

void fcl_capsule_distance(benchmark::State& state, bool nearest_points) {
  const auto input = pairs();
  struct Prepared {
    std::shared_ptr<fcl::Capsuled> a, b;
    fcl::Transform3d pose_a, pose_b;
  };
  std::vector<Prepared> prepared;
  for (const auto& [a, b] : input)
    prepared.push_back({std::make_shared<fcl::Capsuled>(a.radius, (a.p1 - a.p0).norm()),
                        std::make_shared<fcl::Capsuled>(b.radius, (b.p1 - b.p0).norm()), capsule_pose(a),
                        capsule_pose(b)});
  fcl::DistanceRequestd request;
  request.enable_nearest_points = nearest_points;
  std::size_t i = 0;
  for (auto _ : state) {
    const Prepared& p = prepared[i++ & (kPool - 1)];
    fcl::DistanceResultd result;
    benchmark::DoNotOptimize(fcl::distance(p.a.get(), p.pose_a, p.b.get(), p.pose_b, request, result));
  }
}
// With nearest points, as BM_CapsuleClearance (which also forms the separation direction).
void BM_FclCapsuleDistance(benchmark::State& state) { fcl_capsule_distance(state, true); }
BENCHMARK(BM_FclCapsuleDistance);
// The distance only, as BM_CapsuleClearanceValue.
void BM_FclCapsuleDistanceOnly(benchmark::State& state) { fcl_capsule_distance(state, false); }
BENCHMARK(BM_FclCapsuleDistanceOnly);

/// FCL objects for the capsule sets of capsule_sets<M, N>.
struct FclCapsule {
  std::shared_ptr<fcl::Capsuled> shape;
  fcl::Transform3d pose;
};
template <std::size_t Count>
std::vector<std::array<FclCapsule, Count>> fcl_sets(const std::vector<std::array<ssvplan::Capsule, Count>>& sets) {
  std::vector<std::array<FclCapsule, Count>> out(sets.size());
  for (std::size_t k = 0; k < sets.size(); ++k)
    for (std::size_t i = 0; i < Count; ++i)
      out[k][i] = {std::make_shared<fcl::Capsuled>(sets[k][i].radius, (sets[k][i].p1 - sets[k][i].p0).norm()),
                   capsule_pose(sets[k][i])};
  return out;
}

template <std::size_t M, std::size_t N>
double fcl_min_distance(const std::array<FclCapsule, M>& a, const std::array<FclCapsule, N>& b,
                        const fcl::DistanceRequestd& request) {
  double best = std::numeric_limits<double>::infinity();
  for (const FclCapsule& ca : a)
    for (const FclCapsule& cb : b) {
      fcl::DistanceResultd result;
      best = std::min(best, fcl::distance(ca.shape.get(), ca.pose, cb.shape.get(), cb.pose, request, result));
    }
  return best;
}

// The same sets as BM_MinClearanceBatch, every pair through fcl::distance (with nearest points, as ours).
template <std::size_t M, std::size_t N, bool NearestPoints = true>
void BM_FclCapsuleSets(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<M, N>();
  const auto fa = fcl_sets(as);
  const auto fb = fcl_sets(bs);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = NearestPoints;
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & (kSets - 1);
    benchmark::DoNotOptimize(fcl_min_distance(fa[k], fb[k], request));
  }
  state.counters["ns_per_pair"] = benchmark::Counter(static_cast<double>(state.iterations() * M * N),
                                                     benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_FclCapsuleSets<1, 1>)->Name("BM_FclCapsuleSets/1x1");
BENCHMARK(BM_FclCapsuleSets<4, 4>)->Name("BM_FclCapsuleSets/4x4");
BENCHMARK(BM_FclCapsuleSets<6, 6>)->Name("BM_FclCapsuleSets/6x6");
// The distance only, as BM_MinClearanceValueBatch.
BENCHMARK(BM_FclCapsuleSets<4, 4, false>)->Name("BM_FclCapsuleSetsDistanceOnly/4x4");

template <std::size_t M, std::size_t N>
void BM_FclCapsuleSetsTimed(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<M, N>();
  const auto fa = fcl_sets(as);
  const auto fb = fcl_sets(bs);
  fcl::DistanceRequestd request;
  request.enable_nearest_points = true;
  ssvplan_bench::CallTimer timer;
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t k = i++ & (kSets - 1);
    timer.time([&] { benchmark::DoNotOptimize(fcl_min_distance(fa[k], fb[k], request)); });
  }
  timer.report(state);
}
BENCHMARK(BM_FclCapsuleSetsTimed<4, 4>)->Name("BM_FclCapsuleSetsTimed/4x4");

// Agreement on the sets: max |ours - fcl| of the set minimum, over the separated set pairs.
void BM_FclSetAgreement(benchmark::State& state) {
  const auto [as, bs] = capsule_sets<4, 4>();
  const auto fa = fcl_sets(as);
  const auto fb = fcl_sets(bs);
  fcl::DistanceRequestd request;
  double worst = 0.0;
  for (auto _ : state) {
    worst = 0.0;
    for (std::size_t k = 0; k < kSets; ++k) {
      ssvplan::ClearanceResult ours;
      ssvplan::min_clearance(as[k], bs[k], ours);
      if (ours.clearance > 0.0)
        worst = std::max(worst, std::abs(fcl_min_distance(fa[k], fb[k], request) - ours.clearance));
    }
  }
  state.counters["max_abs_diff_m"] = worst;
}
BENCHMARK(BM_FclSetAgreement)->Iterations(1);

// Agreement check printed once: max |ours - fcl| over the pool for separated pairs.
void BM_FclAgreement(benchmark::State& state) {
  const auto input = pairs();
  double worst = 0.0;
  for (auto _ : state) {
    worst = 0.0;
    for (const auto& [a, b] : input) {
      fcl::Capsuled ca(a.radius, (a.p1 - a.p0).norm()), cb(b.radius, (b.p1 - b.p0).norm());
      fcl::DistanceRequestd request;
      fcl::DistanceResultd result;
      const double theirs = fcl::distance(&ca, capsule_pose(a), &cb, capsule_pose(b), request, result);
      const double ours = ssvplan::capsule_clearance(a, b).clearance;
      if (ours > 0.0) worst = std::max(worst, std::abs(theirs - ours));
    }
  }
  state.counters["max_abs_diff_m"] = worst;
}
BENCHMARK(BM_FclAgreement)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
