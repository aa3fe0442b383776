#include "core/statistics.h"

#include <algorithm>
#include <cmath>

namespace clearview {

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const double exact = std::ceil(q * static_cast<double>(v.size()) - 1e-9);  // q n for a whole q n
  const size_t rank = std::clamp<size_t>(static_cast<size_t>(std::max(1.0, exact)), 1, v.size());
  std::nth_element(v.begin(), v.begin() + (rank - 1), v.end());
  return v[rank - 1];
}

}  // namespace clearview
