#pragma once
/// \file mcap_writer.h
/// An indexed MCAP file (https://mcap.dev/spec, major version 0), the log format Foxglove, Rerun and
/// PlotJuggler open: schemas, channels and messages in chunks (zstd-compressed or not), each chunk followed
/// by its message indexes, then a summary (schemas, channels, statistics, chunk indexes) and its offsets, so
/// that a viewer seeks without reading the whole file. Every chunk carries the CRC-32 of its records, the
/// data section and the summary theirs.
///
/// Written by hand: Debian 12 packages no MCAP library (the reference C++ one is header-only upstream, not
/// packaged), and the container is a short specification. The messages are opaque bytes here; the run's
/// channels and their encodings are RunMcap's.

#include <boost/crc.hpp>

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace clearview::app {

class McapWriter {
 public:
  enum class Compression { none, zstd };
  struct Options {
    Compression compression = Compression::zstd;
    /// Uncompressed bytes after which a chunk is closed: a viewer reads at least one chunk per seek.
    std::size_t chunk_size = 1 << 20;
    std::string profile;  ///< the Header's profile ("" for none: the messages are not ROS)
  };

  /// Creates `path` and writes the magic and the header (throws std::runtime_error naming the file).
  McapWriter(const std::string& path, const Options& options);
  /// Finishes the file if close() was not called (errors are then only said on stderr).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// A schema (e.g. "foxglove.SceneUpdate", encoding "protobuf", a FileDescriptorSet); ids from 1.
  std::uint16_t addSchema(const std::string& name, const std::string& encoding, const std::string& data);
  /// A channel of messages of `schema` on `topic` (message encoding e.g. "protobuf"); ids from 0.
  std::uint16_t addChannel(std::uint16_t schema, const std::string& topic, const std::string& encoding,
                           const std::map<std::string, std::string>& metadata = {});
  /// One message, its times in ns (the run's time). Channels' messages should come in time order.
  void write(std::uint16_t channel, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
             const std::string& data);

  /// The last chunk, the summary, the footer; then checks the stream (throws std::runtime_error naming the
  /// file). Idempotent.
  void close();

  const std::string& path() const { return path_; }
  std::uint64_t messageCount() const { return message_count_; }

 private:
  struct Schema {
    std::uint16_t id;
    std::string name, encoding, data;
  };
  struct Channel {
    std::uint16_t id, schema;
    std::string topic, encoding;
    std::map<std::string, std::string> metadata;
  };
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length;
    std::string compression;
    std::uint64_t compressed_size, uncompressed_size;
  };

  /// Appends to the file (and to the data section's CRC while the data section lasts).
  void emit(const std::string& bytes);
  void flushChunk();
  /// The summary's Statistics record, and its Chunk Index records (one per chunk written).
  std::string statisticsRecord() const;
  std::string chunkIndexRecords() const;
  void check(const char* what);

  std::string path_;
  Options options_;
  std::ofstream file_;
  std::uint64_t offset_ = 0;  ///< bytes written so far
  bool in_data_ = true;
  boost::crc_32_type data_crc_;  ///< of the data section, from the leading magic on
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<ChunkIndex> chunk_indexes_;
  /// The open chunk: its records, its time span and each channel's (log time, offset in the records).
  std::string chunk_;
  std::uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_index_;
  std::vector<std::uint32_t> sequence_;  ///< per channel
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
  std::uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  bool closed_ = false;
};

}  // namespace clearview::app
