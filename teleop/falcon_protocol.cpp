#include "teleop/falcon_protocol.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iterator>

namespace clearview::falcon {
namespace {

constexpr uint8_t kOffset = 0x41;

/// A 16-bit value as 4 offset nibbles, least significant first.
void putNibbles(uint16_t value, uint8_t* out) {
  for (int k = 0; k < 4; ++k)
    out[k] = static_cast<uint8_t>(kOffset + ((value >> (4 * k)) & 0xf));
}

int16_t getNibbles(const uint8_t* in) {
  uint16_t v = 0;
  for (int k = 0; k < 4; ++k)
    v |= static_cast<uint16_t>((in[k] - kOffset) & 0xf) << (4 * k);
  return static_cast<int16_t>(v);
}

bool nibble(uint8_t b) {
  return b >= kOffset && b <= kOffset + 0xf;
}

void frame(uint8_t out[kPacketSize]) {
  out[0] = '<';
  out[kPacketSize - 1] = '>';
}

/// Packet-specific checks and decoding of a framed 16-byte buffer.
bool decode(const uint8_t* b, HostPacket& p) {
  for (size_t k = 1; k < kPacketSize - 1; ++k)
    if (!nibble(b[k])) return false;
  for (int m = 0; m < 3; ++m)
    p.motor[m] = getNibbles(b + 1 + 4 * m);
  p.flags = static_cast<uint8_t>(b[13] - kOffset);
  return true;
}

bool decode(const uint8_t* b, DevicePacket& p) {
  for (size_t k = 1; k < 13; ++k)
    if (!nibble(b[k])) return false;
  if (b[13] < kOffset || b[13] > kOffset + 0x7f || b[14] < kOffset) return false;
  for (int m = 0; m < 3; ++m)
    p.encoder[m] = getNibbles(b + 1 + 4 * m);
  const uint8_t status = static_cast<uint8_t>(b[13] - kOffset);
  p.buttons = status & 0xf;
  p.homed = (status >> 4) & kAllHomed;
  return true;
}

using Clock = std::chrono::steady_clock;

int msLeft(Clock::time_point deadline) {
  return static_cast<int>(std::max<long>(
      0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count()));
}

/// Serial bytes until `want` have come or timeout_ms passed; returns how many.
size_t readSome(FtdiTransport& t, uint8_t* out, size_t want, int timeout_ms) {
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  size_t got = 0;
  while (got < want) {
    got += readSerial(t, out + got, want - got, std::max(1, msLeft(deadline)));
    if (Clock::now() >= deadline) break;
  }
  return got;
}

void purge(FtdiTransport& t) {
  t.control(kReset, kPurgeRx);
  t.control(kReset, kPurgeTx);
}

}  // namespace

void encode(const HostPacket& p, uint8_t out[kPacketSize]) {
  frame(out);
  for (int m = 0; m < 3; ++m)
    putNibbles(static_cast<uint16_t>(p.motor[m]), out + 1 + 4 * m);
  out[13] = static_cast<uint8_t>(kOffset + (p.flags & 0xf));
  out[14] = kOffset;
}

void encode(const DevicePacket& p, uint8_t out[kPacketSize]) {
  frame(out);
  for (int m = 0; m < 3; ++m)
    putNibbles(static_cast<uint16_t>(p.encoder[m]), out + 1 + 4 * m);
  out[13] = static_cast<uint8_t>(kOffset + ((p.buttons & 0xf) | ((p.homed & kAllHomed) << 4)));
  out[14] = kOffset;
}

template <class Packet>
int PacketParser<Packet>::feed(const uint8_t* data, size_t size) {
  int complete = 0;
  for (size_t i = 0; i < size; ++i) {
    const uint8_t byte = data[i];
    if (size_ == 0) {
      if (byte == '<') buffer_[size_++] = byte;
      continue;  // bytes between packets: skipped (counted with the packet they broke, if any)
    }
    if (byte == '<') {  // a new packet starts inside the last: that one was cut short
      ++malformed_;
      size_ = 0;
      buffer_[size_++] = byte;
      continue;
    }
    buffer_[size_++] = byte;
    if (size_ < kPacketSize) continue;
    size_ = 0;
    Packet p;
    if (byte == '>' && decode(buffer_, p)) {
      latest_ = p;
      ++packets_;
      ++complete;
    } else {
      ++malformed_;
    }
  }
  return complete;
}

template class PacketParser<HostPacket>;
template class PacketParser<DevicePacket>;

size_t readSerial(FtdiTransport& t, uint8_t* data, size_t capacity, int timeout_ms) {
  uint8_t raw[8 * kUsbPacketSize];
  // At most as many raw bytes as fit the caller's data plus the status bytes of their packets.
  const size_t packets = std::max<size_t>(1, std::min<size_t>(8, (capacity + 61) / 62));
  const size_t n = t.read(raw, packets * kUsbPacketSize, timeout_ms);
  size_t out = 0;
  for (size_t start = 0; start < n; start += kUsbPacketSize) {
    const size_t end = std::min(n, start + kUsbPacketSize);
    for (size_t k = start + kStatusBytes; k < end && out < capacity; ++k)
      data[out++] = raw[k];
  }
  return out;
}

void setNormalMode(FtdiTransport& t) {
  t.control(kLatencyTimer, kLatencyNormal);
  t.control(kBaudRate, kBaudNormal);
  purge(t);
}

bool firmwareRunning(FtdiTransport& t, int timeout_ms) {
  uint8_t packet[kPacketSize];
  encode(HostPacket(), packet);  // no torque, LEDs off
  PacketParser<DevicePacket> parser;
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  do {
    t.write(packet, sizeof packet);
    uint8_t in[4 * kPacketSize];
    const size_t n = readSerial(t, in, sizeof in, 10);
    if (parser.feed(in, n) > 0) return true;
  } while (Clock::now() < deadline);
  return false;
}

void loadFirmware(FtdiTransport& t, const std::vector<uint8_t>& firmware, int tries,
                  void (*progress)(size_t, size_t)) {
  if (firmware.empty()) throw FalconError("falcon: the firmware image is empty");
  // The boot loader listens at 9600 baud, 8N1, no flow control, after a DTR pulse.
  purge(t);
  t.control(kLatencyTimer, kLatencyFirmware);
  t.control(kBaudRate, kBaudFirmwareCheck);
  t.control(kLineProperties, kLine8N1);
  t.control(kFlowControl, kFlowControlOff);
  t.control(kModemControl, kRtsLow);
  t.control(kModemControl, kDtrLow);
  t.control(kModemControl, kDtrHigh);
  uint8_t reply[8];
  size_t got = 0;
  bool answered = false;
  for (int attempt = 0; attempt < tries && !answered; ++attempt) {
    t.write(kHandshakeQuery.data(), kHandshakeQuery.size());
    got = readSome(t, reply, 5, 100);  // the reply, or a leading 0x00 and the reply (some hosts see it)
    const size_t skip = got == 5 && reply[0] == 0x00 ? 1 : 0;
    answered = got - skip == kHandshakeReply.size() &&
               std::equal(kHandshakeReply.begin(), kHandshakeReply.end(), reply + skip);
  }
  if (!answered)
    throw FalconError("falcon: the boot loader did not answer the firmware handshake in " +
                      std::to_string(tries) + " tries (sent " + hex(kHandshakeQuery.data(), 3) +
                      ", expected [00] " + hex(kHandshakeReply.data(), 4) + ", last reply " +
                      (got ? hex(reply, got) : "nothing") +
                      "): unplug the Falcon's power and USB, plug them back and try again");
  t.control(kModemControl, kDtrLow);
  t.control(kBaudRate, kBaudFirmwareLoad);
  t.write(&kLoadQuery, 1);
  uint8_t echo = 0;
  if (readSome(t, &echo, 1, 1000) != 1 || echo != kLoadQuery)
    throw FalconError("falcon: the boot loader did not echo the load query 'A' (" +
                      (echo ? hex(&echo, 1) : std::string("nothing")) + " came back)");
  uint8_t back[kFirmwareChunk];
  for (size_t sent = 0; sent < firmware.size();) {
    const size_t n = std::min(kFirmwareChunk, firmware.size() - sent);
    t.write(firmware.data() + sent, n);
    const size_t m = readSome(t, back, n, 1000);
    if (m != n)
      throw FalconError("falcon: firmware bytes " + std::to_string(sent) + ".." +
                        std::to_string(sent + n - 1) + ": " + std::to_string(m) + " of " + std::to_string(n) +
                        " echoed back");
    for (size_t k = 0; k < n; ++k)
      if (back[k] != firmware[sent + k])
        throw FalconError("falcon: firmware byte " + std::to_string(sent + k) + " echoed as " +
                          hex(back + k, 1) + ", sent " + hex(&firmware[sent + k], 1));
    sent += n;
    if (progress) progress(sent, firmware.size());
  }
  setNormalMode(t);
}

std::vector<uint8_t> readFirmwareFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("falcon.firmware = " + path + ": cannot read the file");
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.empty() || bytes.size() > 65536)
    throw std::invalid_argument("falcon.firmware = " + path + ": " + std::to_string(bytes.size()) +
                                " bytes, not a Falcon firmware image (Novint's are about 7-9 KB)");
  return bytes;
}

std::string hex(const uint8_t* data, size_t size) {
  std::string s;
  char b[4];
  for (size_t k = 0; k < size; ++k) {
    std::snprintf(b, sizeof b, "%s%02x", k ? " " : "", data[k]);
    s += b;
  }
  return s;
}

}  // namespace clearview::falcon
