#include "core/statistics.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/check.h"

namespace wheelsight::core {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckQuantile(double q) { WS_CHECK(q >= 0.0 && q <= 1.0, "quantile " << q << " is outside [0, 1]"); }

}  // namespace

double Quantile(std::vector<double> values, double q) {
  CheckQuantile(q);
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double rank = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  return values[lo] + (rank - static_cast<double>(lo)) * (values[hi] - values[lo]);
}

double NearestRankQuantile(std::vector<double> values, double q) {
  CheckQuantile(q);
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const double rank = std::ceil(q * values.size());
  const size_t i = static_cast<size_t>(std::clamp(rank, 1.0, static_cast<double>(values.size()))) - 1;
  return values[i];
}

double Median(std::vector<double>* values) {
  if (values->empty()) return kNaN;
  const size_t mid = values->size() / 2;
  std::nth_element(values->begin(), values->begin() + mid, values->end());
  double m = (*values)[mid];
  if (values->size() % 2 == 0) {
    const double lower = *std::max_element(values->begin(), values->begin() + mid);
    m = 0.5 * (m + lower);
  }
  return m;
}

double UpperMedian(std::vector<double>* values) {
  if (values->empty()) return kNaN;
  const size_t mid = values->size() / 2;
  std::nth_element(values->begin(), values->begin() + mid, values->end());
  return (*values)[mid];
}

}  // namespace wheelsight::core
