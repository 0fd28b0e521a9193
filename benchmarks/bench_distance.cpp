// ns per segment pair and per capsule batch, side by side with FCL's capsule-capsule distance.
//
//   cmake -S . -B build/bench -G Ninja -DSSVPLAN_BUILD_BENCHMARKS=ON && cmake --build build/bench
//   ./build/bench/benchmarks/bench_distance --benchmark_repetitions=5 --benchmark_report_aggregates_only
#include <benchmark/benchmark.h>

#include <array>
#include <memory>
#include <random>
#include <vector>

#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/distance.h>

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

template <std::size_t M, std::size_t N>
void BM_MinClearanceBatch(benchmark::State& state) {
  std::mt19937_64 rng(2);
  std::vector<std::array<ssvplan::Capsule, M>> as(64);
  std::vector<std::array<ssvplan::Capsule, N>> bs(64);
  for (auto& set : as) for (auto& c : set) c = random_capsule(rng, 0.0);
  for (auto& set : bs) for (auto& c : set) c = random_capsule(rng, 0.6);
  std::size_t i = 0;
  ssvplan::ClearanceResult result;
  for (auto _ : state) {
    const std::size_t k = i++ & 63;
    benchmark::DoNotOptimize(ssvplan::min_clearance(as[k], bs[k], result));
    benchmark::DoNotOptimize(result.clearance);
  }
  state.counters["ns_per_pair"] = benchmark::Counter(
      static_cast<double>(state.iterations() * M * N), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_MinClearanceBatch<4, 4>)->Name("BM_MinClearanceBatch/4x4");
BENCHMARK(BM_MinClearanceBatch<6, 6>)->Name("BM_MinClearanceBatch/6x6");

// FCL: a capsule is centred at the origin along z; place it with the transform of our segment.
fcl::Transform3d capsule_pose(const ssvplan::Capsule& c) {
  const Eigen::Vector3d axis = c.p1 - c.p0;
  fcl::Transform3d pose = fcl::Transform3d::Identity();
  pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
  pose.translation() = 0.5 * (c.p0 + c.p1);
  return pose;
}

void BM_FclCapsuleDistance(benchmark::State& state) {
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
  request.enable_nearest_points = true;
  std::size_t i = 0;
  for (auto _ : state) {
    const Prepared& p = prepared[i++ & (kPool - 1)];
    fcl::DistanceResultd result;
    benchmark::DoNotOptimize(fcl::distance(p.a.get(), p.pose_a, p.b.get(), p.pose_b, request, result));
  }
}
BENCHMARK(BM_FclCapsuleDistance);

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
