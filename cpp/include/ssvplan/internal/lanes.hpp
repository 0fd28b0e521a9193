// Lane types for the real-time kernels that run over several capsules or joints at once.
//
// ScalarLanes holds one double; PackedLanes two, in an SSE2 register (every x86-64 has one). Each
// operation is one IEEE operation per lane with the semantics of the scalar expression it stands for
// (min and max as std::min and std::max, including the NaN cases), so a kernel written once on a lane
// type gives bit for bit the same results on either. Lanes is the widest type the target has.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#if defined(__SSE2__) || defined(_M_X64)
#include <emmintrin.h>
#define SSVPLAN_HAVE_PACKED_LANES 1
#endif

namespace ssvplan::internal {

struct ScalarLanes {
  static constexpr std::size_t kWidth = 1;
  struct Mask {
    bool m;
    friend Mask operator&&(Mask a, Mask b) noexcept { return {a.m && b.m}; }
    friend Mask operator||(Mask a, Mask b) noexcept { return {a.m || b.m}; }
    friend Mask operator!(Mask a) noexcept { return {!a.m}; }
    /// Bit l set when lane l is true.
    int bits() const noexcept { return m ? 1 : 0; }
    static Mask from_bits(unsigned bits) noexcept { return {(bits & 1u) != 0u}; }
  };
  static constexpr int kAllLanes = 1;
  double v;

  static ScalarLanes load(const double* p) noexcept { return {*p}; }
  /// Lane l from p[l * stride] (the same field of consecutive structures).
  static ScalarLanes load_strided(const double* p, std::ptrdiff_t /*stride*/) noexcept { return {*p}; }
  static ScalarLanes broadcast(double x) noexcept { return {x}; }
  void store(double* p) const noexcept { *p = v; }
  friend ScalarLanes operator+(ScalarLanes a, ScalarLanes b) noexcept { return {a.v + b.v}; }
  friend ScalarLanes operator-(ScalarLanes a, ScalarLanes b) noexcept { return {a.v - b.v}; }
  friend ScalarLanes operator*(ScalarLanes a, ScalarLanes b) noexcept { return {a.v * b.v}; }
  friend ScalarLanes operator/(ScalarLanes a, ScalarLanes b) noexcept { return {a.v / b.v}; }
  friend ScalarLanes operator-(ScalarLanes a) noexcept { return {-a.v}; }
  friend Mask operator<(ScalarLanes a, ScalarLanes b) noexcept { return {a.v < b.v}; }
  friend Mask operator>(ScalarLanes a, ScalarLanes b) noexcept { return {a.v > b.v}; }
  friend Mask operator<=(ScalarLanes a, ScalarLanes b) noexcept { return {a.v <= b.v}; }
  friend Mask operator==(ScalarLanes a, ScalarLanes b) noexcept { return {a.v == b.v}; }
  friend Mask operator!=(ScalarLanes a, ScalarLanes b) noexcept { return {a.v != b.v}; }
  friend ScalarLanes select(Mask m, ScalarLanes x, ScalarLanes y) noexcept { return {m.m ? x.v : y.v}; }
  /// m ? x : 0
  friend ScalarLanes select_or_zero(Mask m, ScalarLanes x) noexcept { return {m.m ? x.v : 0.0}; }
  friend ScalarLanes min(ScalarLanes a, ScalarLanes b) noexcept { return {std::min(a.v, b.v)}; }
  friend ScalarLanes max(ScalarLanes a, ScalarLanes b) noexcept { return {std::max(a.v, b.v)}; }
  friend ScalarLanes abs(ScalarLanes a) noexcept { return {std::abs(a.v)}; }
  /// a with its sign bit flipped where b's is set (-a for b < 0 and b = -0, a otherwise).
  friend ScalarLanes flip_sign(ScalarLanes a, ScalarLanes b) noexcept { return {std::signbit(b.v) ? -a.v : a.v}; }
  friend ScalarLanes sqrt(ScalarLanes a) noexcept { return {std::sqrt(a.v)}; }
  /// floor for x >= 0 (NaN stays NaN).
  friend ScalarLanes floor_non_negative(ScalarLanes a) noexcept { return {std::floor(a.v)}; }
  friend Mask is_finite(ScalarLanes a) noexcept { return {std::isfinite(a.v)}; }
};

#if defined(SSVPLAN_HAVE_PACKED_LANES)
struct PackedLanes {
  static constexpr std::size_t kWidth = 2;
  struct Mask {
    __m128d m;
    friend Mask operator&&(Mask a, Mask b) noexcept { return {_mm_and_pd(a.m, b.m)}; }
    friend Mask operator||(Mask a, Mask b) noexcept { return {_mm_or_pd(a.m, b.m)}; }
    friend Mask operator!(Mask a) noexcept { return {_mm_xor_pd(a.m, _mm_castsi128_pd(_mm_set1_epi32(-1)))}; }
    int bits() const noexcept { return _mm_movemask_pd(m); }
    /// Lane l true when bit l is set; bits above the lowest two are ignored. One load from a table.
    static Mask from_bits(unsigned bits) noexcept {
      alignas(16) static constexpr long long kMasks[4][2] = {{0, 0}, {-1, 0}, {0, -1}, {-1, -1}};
      return {_mm_load_pd(reinterpret_cast<const double*>(kMasks[bits & 3u]))};
    }
  };
  static constexpr int kAllLanes = 3;
  __m128d v;

  static PackedLanes load(const double* p) noexcept { return {_mm_loadu_pd(p)}; }
  /// Lane l from p[l * stride] (the same field of consecutive structures): two 8-byte loads.
  static PackedLanes load_strided(const double* p, std::ptrdiff_t stride) noexcept {
    return {_mm_loadh_pd(_mm_load_sd(p), p + stride)};
  }
  static PackedLanes broadcast(double x) noexcept { return {_mm_set1_pd(x)}; }
  void store(double* p) const noexcept { _mm_storeu_pd(p, v); }
  friend PackedLanes operator+(PackedLanes a, PackedLanes b) noexcept { return {_mm_add_pd(a.v, b.v)}; }
  friend PackedLanes operator-(PackedLanes a, PackedLanes b) noexcept { return {_mm_sub_pd(a.v, b.v)}; }
  friend PackedLanes operator*(PackedLanes a, PackedLanes b) noexcept { return {_mm_mul_pd(a.v, b.v)}; }
  friend PackedLanes operator/(PackedLanes a, PackedLanes b) noexcept { return {_mm_div_pd(a.v, b.v)}; }
  friend PackedLanes operator-(PackedLanes a) noexcept { return {_mm_xor_pd(a.v, _mm_set1_pd(-0.0))}; }
  friend Mask operator<(PackedLanes a, PackedLanes b) noexcept { return {_mm_cmplt_pd(a.v, b.v)}; }
  friend Mask operator>(PackedLanes a, PackedLanes b) noexcept { return {_mm_cmpgt_pd(a.v, b.v)}; }
  friend Mask operator<=(PackedLanes a, PackedLanes b) noexcept { return {_mm_cmple_pd(a.v, b.v)}; }
  friend Mask operator==(PackedLanes a, PackedLanes b) noexcept { return {_mm_cmpeq_pd(a.v, b.v)}; }
  friend Mask operator!=(PackedLanes a, PackedLanes b) noexcept { return {_mm_cmpneq_pd(a.v, b.v)}; }
  friend PackedLanes select(Mask m, PackedLanes x, PackedLanes y) noexcept {
    return {_mm_or_pd(_mm_and_pd(m.m, x.v), _mm_andnot_pd(m.m, y.v))};
  }
  friend PackedLanes select_or_zero(Mask m, PackedLanes x) noexcept { return {_mm_and_pd(m.m, x.v)}; }
  /// std::min(a, b) = b < a ? b : a; minpd(x, y) = x < y ? x : y.
  friend PackedLanes min(PackedLanes a, PackedLanes b) noexcept { return {_mm_min_pd(b.v, a.v)}; }
  /// std::max(a, b) = a < b ? b : a; maxpd(x, y) = x > y ? x : y.
  friend PackedLanes max(PackedLanes a, PackedLanes b) noexcept { return {_mm_max_pd(b.v, a.v)}; }
  friend PackedLanes abs(PackedLanes a) noexcept { return {_mm_andnot_pd(_mm_set1_pd(-0.0), a.v)}; }
  friend PackedLanes flip_sign(PackedLanes a, PackedLanes b) noexcept {
    return {_mm_xor_pd(a.v, _mm_and_pd(b.v, _mm_set1_pd(-0.0)))};
  }
  friend PackedLanes sqrt(PackedLanes a) noexcept { return {_mm_sqrt_pd(a.v)}; }
  /// floor for x >= 0 without SSE4.1, exact as std::floor: below 2^31 by truncation to int32; else,
  /// below 2^52, (x + 2^52) - 2^52 is x rounded to an integer, one too many when it rounded up; from 2^52
  /// on every double is an integer.
  friend PackedLanes floor_non_negative(PackedLanes a) noexcept {
    // Below 2^31 (the common case by far) truncation to int32 and back is floor, in two instructions.
    if (_mm_movemask_pd(_mm_cmplt_pd(a.v, _mm_set1_pd(2147483648.0))) == 3)
      return {_mm_cvtepi32_pd(_mm_cvttpd_epi32(a.v))};
    const __m128d two52 = _mm_set1_pd(4503599627370496.0);
    const __m128d rounded = _mm_sub_pd(_mm_add_pd(a.v, two52), two52);
    const __m128d down = _mm_sub_pd(rounded, _mm_and_pd(_mm_cmpgt_pd(rounded, a.v), _mm_set1_pd(1.0)));
    const __m128d small = _mm_cmplt_pd(a.v, two52);  // false for NaN: NaN is kept
    return {_mm_or_pd(_mm_and_pd(small, down), _mm_andnot_pd(small, a.v))};
  }
  /// x - x is 0 for finite x and NaN otherwise.
  friend Mask is_finite(PackedLanes a) noexcept { return {_mm_cmpeq_pd(_mm_sub_pd(a.v, a.v), _mm_setzero_pd())}; }
};
using Lanes = PackedLanes;
#else
using Lanes = ScalarLanes;
#endif

}  // namespace ssvplan::internal
