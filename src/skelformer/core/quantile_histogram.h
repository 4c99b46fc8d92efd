// A quantile of many values in constant memory (core: no LibTorch).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace skelformer {

/// Counts of non-negative floats in bins 2^-11 of their value wide (a float's exponent and its top 11 mantissa
/// bits), from 2^-10 to 2^14: a quantile to within 0.03 % (half a bin) in 384 kB, whatever the number of values
/// (a triangulation's reprojection errors over a long capture). The lowest and the highest rank are the exact
/// minimum and maximum; a quantile that falls among the values below 2^-10 is reported as the minimum, one among
/// those at or above 2^14 as the maximum. The bins are allocated by the first add().
class QuantileHistogram {
 public:
  /// Counts v (negative and NaN values are ignored).
  void add(float v) {
    if (!(v >= 0.f)) return;
    if (counts_.empty()) counts_.assign(kBins + 2, 0);
    ++counts_[bin(v)];
    ++n_;
    lo_ = std::min(lo_, v);
    hi_ = std::max(hi_, v);
  }
  /// The value at rank ceil(q n) - 1 of the sorted values, q in [0, 1] (NaN when there are none).
  double quantile(double q) const {
    if (n_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const uint64_t rank = std::min<uint64_t>(n_ - 1, static_cast<uint64_t>(std::ceil(q * double(n_))) - (q > 0 ? 1 : 0));
    if (rank == 0) return lo_;
    if (rank == n_ - 1) return hi_;
    uint64_t seen = 0;
    size_t b = 0;
    for (; b + 1 < counts_.size(); ++b) {
      seen += counts_[b];
      if (seen > rank) break;
    }
    if (b == 0) return lo_;
    if (b == kBins + 1) return hi_;
    return std::clamp(centre(b - 1), double(lo_), double(hi_));
  }

 private:
  static constexpr int kMantissaBits = 11, kMinExponent = -10, kMaxExponent = 14;
  static constexpr size_t kBins = size_t(kMaxExponent - kMinExponent) << kMantissaBits;
  static uint32_t bits(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    return u;
  }
  static uint32_t first_key() { return bits(std::ldexp(1.f, kMinExponent)) >> (23 - kMantissaBits); }
  // 0: below the range; 1 .. kBins: the regular bins; kBins + 1: at or above 2^kMaxExponent.
  static size_t bin(float v) {
    const uint32_t key = bits(v) >> (23 - kMantissaBits);
    if (key < first_key()) return 0;
    return std::min<size_t>(kBins + 1, key - first_key() + 1);
  }
  // The middle of regular bin r's range of values (r = 0 .. kBins - 1).
  static double centre(size_t r) {
    const uint32_t lo = (uint32_t(r) + first_key()) << (23 - kMantissaBits), hi = lo + (1u << (23 - kMantissaBits));
    float a, z;
    std::memcpy(&a, &lo, 4);
    std::memcpy(&z, &hi, 4);
    return 0.5 * (double(a) + double(z));
  }
  std::vector<uint64_t> counts_;
  uint64_t n_ = 0;
  float lo_ = std::numeric_limits<float>::infinity(), hi_ = 0.f;
};

}  // namespace skelformer
