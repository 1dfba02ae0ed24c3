#include "core/statistics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace wheelsight::core {
namespace {

// Answers from numpy.quantile(values, q) (method "linear", the default).
TEST(Quantile, MatchesNumpyLinear) {
  EXPECT_DOUBLE_EQ(Quantile({1, 2, 3, 4}, 0.25), 1.75);
  EXPECT_DOUBLE_EQ(Quantile({1, 2, 3, 4}, 0.75), 3.25);
  EXPECT_DOUBLE_EQ(Quantile({7, 1, 3, 5, 9}, 0.25), 3.0);
  EXPECT_DOUBLE_EQ(Quantile({7, 1, 3, 5, 9}, 0.75), 7.0);
  std::vector<double> twenty;
  for (int i = 20; i >= 1; --i) twenty.push_back(i);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 0.5), 10.5);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 0.95), 19.05);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 0.0), 1.0);
  EXPECT_DOUBLE_EQ(Quantile(twenty, 1.0), 20.0);
  EXPECT_DOUBLE_EQ(Quantile({7.0}, 0.95), 7.0);
}

// The nearest-rank examples of Wikipedia's "Percentile" (numpy.quantile's method="inverted_cdf").
TEST(NearestRankQuantile, MatchesNumpyInvertedCdf) {
  const std::vector<double> v = {15, 20, 35, 40, 50};
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 0.05), 15.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 0.30), 20.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 0.40), 20.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 0.50), 35.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 1.00), 50.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(v, 0.00), 15.0);
  EXPECT_DOUBLE_EQ(NearestRankQuantile({4, 1, 3, 2}, 0.5), 2.0);  // the lower middle value
  std::vector<double> twenty;
  for (int i = 20; i >= 1; --i) twenty.push_back(i);
  EXPECT_DOUBLE_EQ(NearestRankQuantile(twenty, 0.95), 19.0);
}

TEST(NearestRankQuantile, IsAlwaysOneOfTheValues) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> value(-5.0, 5.0), q(0.0, 1.0);
  int failures = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> v(1 + trial % 17);
    for (double& x : v) x = value(rng);
    const double r = NearestRankQuantile(v, q(rng));
    failures += std::find(v.begin(), v.end(), r) == v.end();
  }
  EXPECT_EQ(failures, 0);
}

TEST(Median, MeanOfTheMiddleValuesForEvenCounts) {
  std::vector<double> odd = {5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(Median(&odd), 3.0);
  std::vector<double> even = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(Median(&even), 2.5);
  std::vector<double> one = {-7};
  EXPECT_DOUBLE_EQ(Median(&one), -7.0);
}

TEST(Median, AgreesWithQuantileAtOneHalf) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> value(0.0, 10.0);
  int failures = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> v(1 + trial % 12);
    for (double& x : v) x = value(rng);
    const double q = Quantile(v, 0.5);
    failures += std::abs(Median(&v) - q) > 1e-12;
  }
  EXPECT_EQ(failures, 0);
}

TEST(UpperMedian, LargerMiddleValueForEvenCounts) {
  std::vector<double> odd = {5, 1, 4, 2, 3};
  EXPECT_DOUBLE_EQ(UpperMedian(&odd), 3.0);
  std::vector<double> even = {4, 1, 3, 2};
  EXPECT_DOUBLE_EQ(UpperMedian(&even), 3.0);
  std::vector<double> two = {9, 8};
  EXPECT_DOUBLE_EQ(UpperMedian(&two), 9.0);
}

TEST(OrderStatistics, NoValuesGiveNaN) {
  std::vector<double> none;
  EXPECT_TRUE(std::isnan(Quantile(none, 0.5)));
  EXPECT_TRUE(std::isnan(NearestRankQuantile(none, 0.5)));
  EXPECT_TRUE(std::isnan(Median(&none)));
  EXPECT_TRUE(std::isnan(UpperMedian(&none)));
}

TEST(OrderStatisticsDeathTest, QuantileOutsideZeroOneIsAProgrammerError) {
  const std::vector<double> v = {1, 2, 3};
  EXPECT_DEATH(Quantile(v, 95), "outside \\[0, 1\\]");  // a percentile passed by mistake
  EXPECT_DEATH(Quantile(v, -0.1), "outside \\[0, 1\\]");
  EXPECT_DEATH(Quantile(v, std::nan("")), "outside \\[0, 1\\]");
  EXPECT_DEATH(NearestRankQuantile(v, 50), "outside \\[0, 1\\]");
  EXPECT_DEATH(NearestRankQuantile(v, 1.0000001), "outside \\[0, 1\\]");
  // Checked before anything else: an empty input does not hide the mistake.
  EXPECT_DEATH(Quantile({}, 2.0), "outside \\[0, 1\\]");
}

}  // namespace
}  // namespace wheelsight::core
