#include "core/number_parsing.h"

#include <cmath>
#include <cstdlib>

namespace clearview {

bool parseFiniteNumber(const std::string& token, double& value) {
  if (token.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size() || !std::isfinite(v)) return false;
  value = v;
  return true;
}

}  // namespace clearview
