#pragma once
/// \file run_log.h
/// log.csv: its columns are declared once, as a table of name and formatter (run_log.cpp), from which the
/// header and every row are written.

#include "app/output_tick.h"

#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace clearview::app {

/// One column of log.csv: its name and how a tick's value is written (appended to the row).
struct LogColumn {
  std::string name;
  std::function<void(const OutputTick&, std::string& row)> write;
};

/// The columns of log.csv, in order.
const std::vector<LogColumn>& logColumns();

class RunLog {
 public:
  /// Opens `file` and writes the header (throws std::runtime_error naming the file); an empty file name
  /// makes a log that writes nothing. `rows` and `decimation` are for the size warning of the first row.
  RunLog(const std::string& file, long rows, int decimation);

  void write(const OutputTick& tick);
  /// Keeps what was written, on the way out of a failed run.
  void flush() { out_.flush(); }
  /// Closes the log and checks it was written in full (throws std::runtime_error naming the file).
  void close();

 private:
  std::string file_;
  long rows_;
  int decimation_;
  std::ofstream out_;
  std::string row_;
  bool first_ = true;
};

}  // namespace clearview::app
