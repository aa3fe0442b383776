#include "app/mcap_writer.h"

#include <zstd.h>

#include <cstdio>
#include <stdexcept>

namespace clearview::app {
namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::size_t kMagicSize = 8;

enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// The specification's primitive encodings: little-endian integers, strings and byte arrays prefixed by a
// uint32 length, maps prefixed by their length in bytes.
void put8(std::string& b, std::uint8_t v) {
  b.push_back(static_cast<char>(v));
}
template <class T>
void putLe(std::string& b, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i)
    b.push_back(static_cast<char>((static_cast<std::uint64_t>(v) >> (8 * i)) & 0xff));
}
void put16(std::string& b, std::uint16_t v) {
  putLe(b, v);
}
void put32(std::string& b, std::uint32_t v) {
  putLe(b, v);
}
void put64(std::string& b, std::uint64_t v) {
  putLe(b, v);
}
void putString(std::string& b, const std::string& s) {
  put32(b, static_cast<std::uint32_t>(s.size()));
  b += s;
}
std::string record(Opcode op, const std::string& content) {
  std::string r;
  r.reserve(9 + content.size());
  put8(r, op);
  put64(r, content.size());
  r += content;
  return r;
}
std::uint32_t crc32(const std::string& bytes) {
  boost::crc_32_type crc;
  crc.process_bytes(bytes.data(), bytes.size());
  return crc.checksum();
}

}  // namespace

McapWriter::McapWriter(const std::string& path, const Options& options)
    : path_(path), options_(options), file_(path, std::ios::binary | std::ios::trunc) {
  if (!file_) throw std::runtime_error(path + ": cannot create the MCAP file");
  emit(std::string(kMagic, kMagicSize));
  std::string header;
  putString(header, options_.profile);
  putString(header, "clearview");
  emit(record(kHeader, header));
  check("writing the header");
}

McapWriter::~McapWriter() {
  if (closed_) return;
  try {
    close();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clearview: %s\n", e.what());
  }
}

namespace {
std::string schemaRecord(std::uint16_t id, const std::string& name, const std::string& encoding,
                         const std::string& data) {
  std::string c;
  put16(c, id);
  putString(c, name);
  putString(c, encoding);
  putString(c, data);
  return record(kSchema, c);
}
}  // namespace

std::uint16_t McapWriter::addSchema(const std::string& name, const std::string& encoding,
                                    const std::string& data) {
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  schemas_.push_back({id, name, encoding, data});
  chunk_ += schemaRecord(id, name, encoding, data);  // in the chunk, before the first message that needs it
  return id;
}

namespace {
std::string channelRecord(std::uint16_t id, std::uint16_t schema, const std::string& topic,
                          const std::string& encoding, const std::map<std::string, std::string>& metadata) {
  std::string c, map;
  put16(c, id);
  put16(c, schema);
  putString(c, topic);
  putString(c, encoding);
  for (const auto& [k, v] : metadata) {
    putString(map, k);
    putString(map, v);
  }
  put32(c, static_cast<std::uint32_t>(map.size()));
  c += map;
  return record(kChannel, c);
}
}  // namespace

std::uint16_t McapWriter::addChannel(std::uint16_t schema, const std::string& topic,
                                     const std::string& encoding,
                                     const std::map<std::string, std::string>& metadata) {
  if (schema == 0 || schema > schemas_.size())
    throw std::logic_error("McapWriter: channel " + topic + " names an unknown schema");
  const auto id = static_cast<std::uint16_t>(channels_.size());
  channels_.push_back({id, schema, topic, encoding, metadata});
  sequence_.push_back(0);
  chunk_ += channelRecord(id, schema, topic, encoding, metadata);
  return id;
}

void McapWriter::write(std::uint16_t channel, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                       const std::string& data) {
  if (closed_) throw std::logic_error("McapWriter: write after close");
  if (channel >= channels_.size()) throw std::logic_error("McapWriter: unknown channel");
  if (chunk_index_.empty()) {
    chunk_start_ = chunk_end_ = log_time_ns;
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  chunk_index_[channel].emplace_back(log_time_ns, chunk_.size());
  std::string c;
  c.reserve(22 + data.size());
  put16(c, channel);
  put32(c, sequence_[channel]++);
  put64(c, log_time_ns);
  put64(c, publish_time_ns);
  c += data;
  chunk_ += record(kMessage, c);
  if (message_count_ == 0) first_time_ = last_time_ = log_time_ns;
  first_time_ = std::min(first_time_, log_time_ns);
  last_time_ = std::max(last_time_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel];
  if (chunk_.size() >= options_.chunk_size) flushChunk();
}

void McapWriter::emit(const std::string& bytes) {
  file_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (in_data_) data_crc_.process_bytes(bytes.data(), bytes.size());
  offset_ += bytes.size();
}

void McapWriter::check(const char* what) {
  if (!file_) throw std::runtime_error(path_ + ": " + what + " failed (disk full?)");
}

void McapWriter::flushChunk() {
  if (chunk_.empty()) return;
  // A chunk holding only schema and channel records (no message yet) still goes out: the records must
  // precede the messages that use them.
  std::string compressed;
  std::string compression;
  if (options_.compression == Compression::zstd) {
    compressed.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n =
        ZSTD_compress(compressed.data(), compressed.size(), chunk_.data(), chunk_.size(), 3);
    if (ZSTD_isError(n)) throw std::runtime_error(path_ + ": zstd: " + ZSTD_getErrorName(n));
    compressed.resize(n);
    compression = "zstd";
  }
  const std::string& records = compression.empty() ? chunk_ : compressed;
  std::string c;
  put64(c, chunk_start_);
  put64(c, chunk_end_);
  put64(c, chunk_.size());
  put32(c, crc32(chunk_));
  putString(c, compression);
  put64(c, records.size());
  c += records;
  ChunkIndex index{chunk_start_, chunk_end_, offset_, 0, {}, 0, compression, records.size(), chunk_.size()};
  const std::string chunk_record = record(kChunk, c);
  index.length = chunk_record.size();
  emit(chunk_record);
  const std::uint64_t indexes_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    put16(m, channel);
    put32(m, static_cast<std::uint32_t>(entries.size() * 16));
    for (const auto& [time, at] : entries) {
      put64(m, time);
      put64(m, at);
    }
    index.message_index_offsets[channel] = offset_;
    emit(record(kMessageIndex, m));
  }
  index.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(index);
  chunk_.clear();
  chunk_index_.clear();
  check("writing a chunk");
}

std::string McapWriter::statisticsRecord() const {
  std::string st, counts;
  put64(st, message_count_);
  put16(st, static_cast<std::uint16_t>(schemas_.size()));
  put32(st, static_cast<std::uint32_t>(channels_.size()));
  put32(st, 0);  // attachments
  put32(st, 0);  // metadata
  put32(st, static_cast<std::uint32_t>(chunk_indexes_.size()));
  put64(st, first_time_);
  put64(st, last_time_);
  for (const auto& [channel, n] : channel_counts_) {
    put16(counts, channel);
    put64(counts, n);
  }
  put32(st, static_cast<std::uint32_t>(counts.size()));
  st += counts;
  return record(kStatistics, st);
}

std::string McapWriter::chunkIndexRecords() const {
  std::string g;
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::string c, map;
    put64(c, ci.start_time);
    put64(c, ci.end_time);
    put64(c, ci.offset);
    put64(c, ci.length);
    for (const auto& [channel, at] : ci.message_index_offsets) {
      put16(map, channel);
      put64(map, at);
    }
    put32(c, static_cast<std::uint32_t>(map.size()));
    c += map;
    put64(c, ci.message_index_length);
    putString(c, ci.compression);
    put64(c, ci.compressed_size);
    put64(c, ci.uncompressed_size);
    g += record(kChunkIndex, c);
  }
  return g;
}

void McapWriter::close() {
  if (closed_) return;
  closed_ = true;
  flushChunk();
  std::string end;
  put32(end, data_crc_.checksum());
  emit(record(kDataEnd, end));
  in_data_ = false;

  // The summary: every schema and channel again, the statistics, the chunk indexes; each group's place in
  // the summary offsets.
  const std::uint64_t summary_start = offset_;
  boost::crc_32_type summary_crc;
  struct Group {
    Opcode op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](Opcode op, const std::string& bytes) {
    if (bytes.empty()) return;
    groups.push_back({op, offset_, bytes.size()});
    summary_crc.process_bytes(bytes.data(), bytes.size());
    emit(bytes);
  };
  std::string g;
  for (const Schema& s : schemas_)
    g += schemaRecord(s.id, s.name, s.encoding, s.data);
  group(kSchema, g);
  g.clear();
  for (const Channel& ch : channels_)
    g += channelRecord(ch.id, ch.schema, ch.topic, ch.encoding, ch.metadata);
  group(kChannel, g);
  group(kStatistics, statisticsRecord());
  group(kChunkIndex, chunkIndexRecords());

  const std::uint64_t offsets_start = offset_;
  std::string offsets;
  for (const Group& gr : groups) {
    std::string c;
    put8(c, gr.op);
    put64(c, gr.start);
    put64(c, gr.length);
    offsets += record(kSummaryOffset, c);
  }
  summary_crc.process_bytes(offsets.data(), offsets.size());
  emit(offsets);
  // The footer; the summary's CRC runs through its summary_offset_start field.
  std::string footer;
  put8(footer, kFooter);
  put64(footer, 20);
  put64(footer, summary_start);
  put64(footer, offsets_start);
  summary_crc.process_bytes(footer.data(), footer.size());
  put32(footer, summary_crc.checksum());
  emit(footer);
  emit(std::string(kMagic, kMagicSize));
  file_.close();
  check("closing the file");
}

}  // namespace clearview::app
