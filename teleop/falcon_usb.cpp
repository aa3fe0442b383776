#include "teleop/falcon_usb.h"

#include <libusb.h>

#include <algorithm>

namespace clearview {

using falcon::FalconError;

namespace {

constexpr unsigned kTimeoutMs = 1000;  // control transfers and writes: the device answers in microseconds

std::string usbError(const char* what, int code) {
  return std::string("falcon: ") + what + ": " + libusb_error_name(code) +
         (code == LIBUSB_ERROR_NO_DEVICE ? " (the device is gone)" : "");
}

}  // namespace

FalconUsbTransport::FalconUsbTransport(int index) {
  int rc = libusb_init(&context_);
  if (rc != 0) {
    context_ = nullptr;
    throw FalconError(usbError("cannot start libusb", rc) + " (is /dev/bus/usb there?)");
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(context_, &list);
  libusb_device* found = nullptr;
  int count = 0;
  for (ssize_t k = 0; k < n; ++k) {
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(list[k], &desc) != 0) continue;
    if (desc.idVendor != falcon::kVendorId || desc.idProduct != falcon::kProductId) continue;
    if (count++ == index) found = list[k];
  }
  if (found) {
    rc = libusb_open(found, &handle_);
    description_ = "USB bus " + std::to_string(libusb_get_bus_number(found)) + " device " +
                   std::to_string(libusb_get_device_address(found));
  }
  libusb_free_device_list(list, 1);
  auto fail = [this](const std::string& why) {
    if (handle_) libusb_close(handle_);
    handle_ = nullptr;
    libusb_exit(context_);
    context_ = nullptr;
    throw FalconError(why);
  };
  if (!found)
    fail("falcon " + std::to_string(index) + ": no Novint Falcon (USB 0403:cb48) found (" +
         std::to_string(count) + " connected): is it plugged in and powered?");
  if (rc != 0)
    fail(usbError(("cannot open falcon " + std::to_string(index)).c_str(), rc) +
         (rc == LIBUSB_ERROR_ACCESS ? " (install the udev rule of the README, or run as root)" : ""));
  libusb_set_auto_detach_kernel_driver(handle_, 1);  // ftdi_sio, if it bound the chip
  rc = libusb_claim_interface(handle_, 0);
  if (rc != 0) fail(usbError("cannot claim the Falcon's interface 0", rc) + " (another program has it?)");
}

FalconUsbTransport::~FalconUsbTransport() {
  if (handle_) {
    libusb_release_interface(handle_, 0);
    libusb_close(handle_);
  }
  if (context_) libusb_exit(context_);
}

void FalconUsbTransport::control(uint8_t request, uint16_t value) {
  const int rc = libusb_control_transfer(
      handle_, LIBUSB_REQUEST_TYPE_VENDOR | LIBUSB_RECIPIENT_DEVICE | LIBUSB_ENDPOINT_OUT,  // 0x40
      request, value, 0, nullptr, 0, kTimeoutMs);
  if (rc < 0) throw FalconError(usbError(("FTDI request " + std::to_string(request)).c_str(), rc));
}

void FalconUsbTransport::write(const uint8_t* data, size_t size) {
  int sent = 0;
  const int rc = libusb_bulk_transfer(handle_, falcon::kEndpointOut, const_cast<uint8_t*>(data),
                                      static_cast<int>(size), &sent, kTimeoutMs);
  if (rc != 0) throw FalconError(usbError("bulk write", rc));
  if (sent != static_cast<int>(size))
    throw FalconError("falcon: bulk write: " + std::to_string(sent) + " of " + std::to_string(size) +
                      " bytes sent");
}

size_t FalconUsbTransport::read(uint8_t* data, size_t capacity, int timeout_ms) {
  int got = 0;
  const int rc = libusb_bulk_transfer(handle_, falcon::kEndpointIn, data, static_cast<int>(capacity), &got,
                                      static_cast<unsigned>(std::max(1, timeout_ms)));
  if (rc == LIBUSB_ERROR_TIMEOUT) return static_cast<size_t>(got);
  if (rc != 0) throw FalconError(usbError("bulk read", rc));
  return static_cast<size_t>(got);
}

}  // namespace clearview
