#pragma once
/// \file number_parsing.h
/// Strict parsing of numbers in text inputs (model files, scenarios, command lines, CAD models): the whole
/// token must be a finite number. One place, so that every input rejects "1.5x", "nan" and "" alike.

#include <string>

namespace clearview {

/// Parses `token` as a finite decimal number; returns false (value untouched) for anything else (hexadecimal
/// included).
bool parseFiniteNumber(const std::string& token, double& value);

/// Parses `token` as a count or index (a whole non-negative decimal integer that fits a long); returns
/// false (value untouched) for anything else.
bool parseCount(const std::string& token, long& value);

/// A number for a message or a generated file: as printf's %g (6 significant digits, no trailing zeros).
std::string formatNumber(double v);

}  // namespace clearview
