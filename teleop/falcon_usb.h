#pragma once
/// \file falcon_usb.h
/// The Falcon's FTDI chip through libusb-1.0 (Debian's libusb-1.0-0-dev): the Nth device with VID 0x0403
/// and PID 0xCB48, interface 0 claimed (the kernel's ftdi_sio detached if it holds it), vendor requests and
/// blocking bulk transfers. Written here because libnifalcon is not in Debian 12; libftdi would add a
/// layer for six vendor requests.

#include "teleop/falcon_protocol.h"

struct libusb_context;
struct libusb_device_handle;

namespace clearview {

class FalconUsbTransport : public falcon::FtdiTransport {
 public:
  /// Opens Falcon number `index` (0: the first found). Throws falcon::FalconError with the reason: libusb
  /// cannot start, no such device (with how many were found), no permission (the udev rule: README), the
  /// interface is busy.
  explicit FalconUsbTransport(int index);
  ~FalconUsbTransport() override;
  FalconUsbTransport(const FalconUsbTransport&) = delete;
  FalconUsbTransport& operator=(const FalconUsbTransport&) = delete;

  std::string describe() const override { return description_; }
  void control(uint8_t request, uint16_t value) override;
  void write(const uint8_t* data, size_t size) override;
  size_t read(uint8_t* data, size_t capacity, int timeout_ms) override;

 private:
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  std::string description_;
};

}  // namespace clearview
