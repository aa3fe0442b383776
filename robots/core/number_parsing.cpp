#include "core/number_parsing.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace clearview {

bool parseFiniteNumber(const std::string& token, double& value) {
  // Decimal only: strtod also reads hexadecimal ("0x1e" was a duration of 30 s) and skips leading spaces.
  if (token.empty() || std::isspace(static_cast<unsigned char>(token.front())) ||
      token.find_first_of("xXpP") != std::string::npos)
    return false;
  char* end = nullptr;
  const double v = std::strtod(token.c_str(), &end);
  if (end != token.c_str() + token.size() || !std::isfinite(v)) return false;
  value = v;
  return true;
}

bool parseCount(const std::string& token, long& value) {
  if (token.empty() || token.find_first_not_of("0123456789") != std::string::npos) return false;
  errno = 0;
  char* end = nullptr;
  const long v = std::strtol(token.c_str(), &end, 10);
  if (errno == ERANGE || end != token.c_str() + token.size()) return false;
  value = v;
  return true;
}

std::string formatNumber(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace clearview
