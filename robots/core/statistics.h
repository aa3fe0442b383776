#pragma once
/// \file statistics.h
/// The one quantile every figure of the project uses (summary.json, sweep.json, the benchmarks).

#include <vector>

namespace clearview {

/// The nearest-rank q-quantile (0 < q <= 1) of `values`: the smallest element such that at least a
/// fraction q of them are no larger (rank ceil(q n), 1-based, in sorted order); 0 for none. An element of
/// the data, never an interpolation: the p99 of 100 values is the 99th, the median of 4 the 2nd.
double quantile(std::vector<double> values, double q);

}  // namespace clearview
