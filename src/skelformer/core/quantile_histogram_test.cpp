#include "skelformer/core/quantile_histogram.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace skelformer {
namespace {

// The value at rank ceil(q n) - 1 of the sorted values, exactly.
double exact_quantile(std::vector<float> v, double q) {
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - (q > 0 ? 1 : 0));
  std::nth_element(v.begin(), v.begin() + i, v.end());
  return v[i];
}

TEST(QuantileHistogram, QuantilesAreTheExactOnesToWithinHalfABin) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> log10(-2.5, 3.5);  // 0.003 .. 3,000 px, across many exponents
  std::vector<float> v;
  QuantileHistogram h;
  for (int i = 0; i < 200000; ++i) {
    v.push_back(static_cast<float>(std::pow(10.0, log10(rng))));
    h.add(v.back());
  }
  for (double q : {0.0, 0.01, 0.5, 0.9, 0.95, 0.999, 1.0}) {
    SCOPED_TRACE(q);
    const double want = exact_quantile(v, q), got = h.quantile(q);
    EXPECT_LE(std::abs(got - want), 2.5e-4 * want + 1e-12) << got << " vs " << want;
  }
  // The ends are the exact minimum and maximum.
  EXPECT_EQ(h.quantile(0.0), *std::min_element(v.begin(), v.end()));
  EXPECT_EQ(h.quantile(1.0), *std::max_element(v.begin(), v.end()));
}

TEST(QuantileHistogram, ValuesOutsideTheRangeAndInvalidOnesAreHandled) {
  QuantileHistogram h;
  EXPECT_TRUE(std::isnan(h.quantile(0.95)));
  h.add(-1.f);
  h.add(std::nanf(""));
  EXPECT_TRUE(std::isnan(h.quantile(0.5)));  // ignored
  // 95 tiny values (below the first bin) and 5 huge ones (above the last): the 95th percentile is a tiny one.
  for (int i = 0; i < 95; ++i) h.add(1e-6f);
  for (int i = 0; i < 5; ++i) h.add(1e6f);
  EXPECT_EQ(h.quantile(0.95), 1e-6f);  // among the values below the range: the minimum
  EXPECT_EQ(h.quantile(0.96), 1e6f);   // among those above it: the maximum
  // Zero is a value (an exact reprojection).
  QuantileHistogram z;
  for (int i = 0; i < 10; ++i) z.add(0.f);
  EXPECT_EQ(z.quantile(0.95), 0.0);
}

}  // namespace
}  // namespace skelformer
