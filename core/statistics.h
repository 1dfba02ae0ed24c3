// Order statistics of a sample: quantiles on one scale, q in [0, 1] (0 the
// smallest value, 1 the largest), and the two medians in use.
//
// Every function returns NaN for no values. q outside [0, 1] (or NaN) is a
// programmer error (WS_CHECK): a percentile on [0, 100] passed by mistake
// fails instead of quietly returning the largest value.
#pragma once

#include <vector>

namespace wheelsight::core {

// Linear interpolation between the closest ranks (NumPy's default, Hyndman &
// Fan type 7): with the values sorted x[0] <= ... <= x[n-1] and h = q (n - 1),
// x[floor(h)] + (h - floor(h)) (x[floor(h) + 1] - x[floor(h)]).
double Quantile(std::vector<double> values, double q);

// Nearest rank (Hyndman & Fan type 1): the smallest value with at least q n
// of the values at or below it, i.e. the ceil(q n)-th smallest (1-based), and
// the smallest value for q = 0. Always one of the values.
double NearestRankQuantile(std::vector<double> values, double q);

// The median: the middle value for odd n, the mean of the two middle values
// for even n (the same as Quantile(values, 0.5) up to rounding). Reorders
// *values (a partial sort, linear time).
double Median(std::vector<double>* values);

// The upper median: the middle value for odd n, the larger of the two middle
// values for even n (element n / 2 of the sorted values). Reorders *values
// (a partial sort, linear time).
double UpperMedian(std::vector<double>* values);

}  // namespace wheelsight::core
