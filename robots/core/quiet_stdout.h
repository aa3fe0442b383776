#pragma once
/// \file quiet_stdout.h
/// ViSP prints diagnostics on std::cout on its own (vpQuadProg, the model-based tracker, the camera XML
/// parser): QuietStdout routes std::cout to nowhere while it lives and gives it back however the scope
/// ends, exceptions included (a std::cout left on a dead buffer crashes the next message).

#include <iostream>
#include <sstream>

namespace clearview {

class QuietStdout {
 public:
  QuietStdout() : saved_(std::cout.rdbuf(sink_.rdbuf())) {}
  ~QuietStdout() { std::cout.rdbuf(saved_); }
  QuietStdout(const QuietStdout&) = delete;
  QuietStdout& operator=(const QuietStdout&) = delete;

 private:
  std::ostringstream sink_;
  std::streambuf* saved_;
};

}  // namespace clearview
