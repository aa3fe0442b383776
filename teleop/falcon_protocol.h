#pragma once
/// \file falcon_protocol.h
/// The Novint Falcon on the wire: an FTDI USB-serial chip (VID 0x0403, PID 0xCB48; bulk OUT 0x02, bulk IN
/// 0x81, every IN packet led by two FTDI status bytes), a firmware that lives in RAM and is loaded at every
/// power-up, then 16-byte packets each way, host-driven at about 1 kHz. Written from the protocol's facts
/// (docs/falcon.md lists them with their sources), not from libnifalcon's code.
///
/// The FTDI side is an interface, FtdiTransport, so that the same start-up and I/O code runs on libusb
/// (FalconUsbTransport) and on the in-process FalconEmulator the tests use.

#include <array>
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace clearview::falcon {

constexpr uint16_t kVendorId = 0x0403;
constexpr uint16_t kProductId = 0xcb48;
constexpr unsigned char kEndpointOut = 0x02;
constexpr unsigned char kEndpointIn = 0x81;
constexpr size_t kUsbPacketSize = 64;  ///< full-speed bulk packet: 2 FTDI status bytes + up to 62 data bytes
constexpr size_t kStatusBytes = 2;

/// FTDI vendor requests (bmRequestType 0x40, wIndex 0) and their values.
enum FtdiRequest : uint8_t {
  kReset = 0,
  kModemControl = 1,
  kFlowControl = 2,
  kBaudRate = 3,
  kLineProperties = 4,
  kLatencyTimer = 9
};
constexpr uint16_t kPurgeRx = 1, kPurgeTx = 2;
constexpr uint16_t kDtrLow = 0x0100, kDtrHigh = 0x0101;  ///< mask in the high byte, state in the low
constexpr uint16_t kRtsLow = 0x0200, kRtsHigh = 0x0202;
constexpr uint16_t kLine8N1 = 0x0008;
constexpr uint16_t kFlowControlOff = 0;
constexpr uint16_t kBaudFirmwareCheck = 0x4138;                ///< 9600 baud: the boot loader's handshake
constexpr uint16_t kBaudFirmwareLoad = 0x15;                   ///< about 140 kbaud: firmware streaming
constexpr uint16_t kBaudNormal = 0x2;                          ///< the firmware's I/O
constexpr uint16_t kLatencyFirmware = 16, kLatencyNormal = 1;  ///< ms

constexpr std::array<uint8_t, 3> kHandshakeQuery = {0x0a, 0x43, 0x0d};
constexpr std::array<uint8_t, 4> kHandshakeReply = {0x0a, 0x44, 0x2c, 0x0d};  ///< sometimes after a 0x00
constexpr uint8_t kLoadQuery = 'A';  ///< sent at the load baud rate, echoed before the firmware
constexpr size_t kFirmwareChunk = 62;

/// Host -> device byte 13 (before the 0x41 offset): LEDs and the homing request (libnifalcon's code, which
/// its header comments contradict; to be checked on a real device).
constexpr uint8_t kHomingMode = 0x1, kLedGreen = 0x2, kLedBlue = 0x4, kLedRed = 0x8;
/// Device -> host byte 13: the grip's buttons (low nibble) and per-motor homed flags (bits 4-6).
constexpr uint8_t kButtonPlus = 0x1, kButtonForward = 0x2, kButtonCentre = 0x4, kButtonMinus = 0x8;
constexpr uint8_t kAllHomed = 0x7;

constexpr size_t kPacketSize = 16;  ///< '<', 14 bytes of nibbles + 0x41, '>'

/// An error talking to the device (a failed transfer, a wrong reply, the device gone).
struct FalconError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// What the host sends each I/O cycle: three motor commands (int16, libnifalcon's scale: -10000 x torque
/// in N m) and byte 13's flags.
struct HostPacket {
  std::array<int16_t, 3> motor{};
  uint8_t flags = 0;
};
/// What the device answers: three encoder counts, the buttons and the homed flags.
struct DevicePacket {
  std::array<int16_t, 3> encoder{};
  uint8_t buttons = 0;
  uint8_t homed = 0;
};

void encode(const HostPacket& p, uint8_t out[kPacketSize]);
void encode(const DevicePacket& p, uint8_t out[kPacketSize]);

/// Reassembles 16-byte packets from a byte stream that may split them, interleave garbage or lose bytes:
/// a packet starts at '<', ends with '>' 15 bytes later and carries only offset nibbles (0x41..0x50; byte
/// 13 of a device packet up to 0x41 + 0x7f); anything else is counted as malformed and skipped, resuming at
/// the next '<'. No allocation.
template <class Packet>
class PacketParser {
 public:
  /// Feeds bytes; returns how many whole packets they completed (the last is in latest()).
  int feed(const uint8_t* data, size_t size);
  const Packet& latest() const { return latest_; }
  long malformed() const { return malformed_; }
  long packets() const { return packets_; }

 private:
  uint8_t buffer_[kPacketSize] = {};
  size_t size_ = 0;
  Packet latest_;
  long malformed_ = 0;
  long packets_ = 0;
};
extern template class PacketParser<HostPacket>;
extern template class PacketParser<DevicePacket>;

/// The FTDI chip as the host sees it through USB. Every call throws FalconError on a failed transfer
/// (naming libusb's error), the device's removal included.
class FtdiTransport {
 public:
  virtual ~FtdiTransport() = default;
  virtual std::string describe() const = 0;
  /// A vendor request (bmRequestType 0x40, wIndex 0, no data).
  virtual void control(uint8_t request, uint16_t value) = 0;
  /// Bulk OUT (endpoint 0x02), the whole buffer.
  virtual void write(const uint8_t* data, size_t size) = 0;
  /// One bulk IN transfer (endpoint 0x81) waiting at most timeout_ms: raw USB packets of up to 64 bytes,
  /// each led by two status bytes. Returns the bytes read, 0 when nothing came.
  virtual size_t read(uint8_t* data, size_t capacity, int timeout_ms) = 0;
};

/// Reads the serial data out of raw FTDI packets: strips the two status bytes of every 64-byte packet.
/// Returns the data bytes (0 when only status came or nothing).
size_t readSerial(FtdiTransport& t, uint8_t* data, size_t capacity, int timeout_ms);

/// Start-up in the device's order, every reply checked; throws FalconError naming the step that failed:
/// the boot loader's handshake at 9600 baud (query 0A 43 0D, reply [00] 0A 44 2C 0D, `tries` times), the
/// load query 'A' at the load rate, the firmware in chunks of at most 62 bytes each echoed back and
/// compared, then the normal mode (latency 1 ms, divisor 0x2, purged). `progress` (may be null) is told the
/// bytes sent so far.
void loadFirmware(FtdiTransport& t, const std::vector<uint8_t>& firmware, int tries = 20,
                  void (*progress)(size_t sent, size_t total) = nullptr);
/// Normal mode alone: latency 1 ms, divisor 0x2, both buffers purged.
void setNormalMode(FtdiTransport& t);
/// True when the device answers an I/O packet within timeout_ms (its firmware is running): the check made
/// before loading, so that a Falcon already started is not reloaded.
bool firmwareRunning(FtdiTransport& t, int timeout_ms);

/// Reads a firmware file (the user's copy of Novint's): throws std::invalid_argument naming the file when it
/// cannot be read or its size is not that of a firmware image (1 byte .. 64 KiB).
std::vector<uint8_t> readFirmwareFile(const std::string& path);

/// "0a 44 2c 0d": bytes for messages.
std::string hex(const uint8_t* data, size_t size);

}  // namespace clearview::falcon
