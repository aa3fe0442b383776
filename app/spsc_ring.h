#pragma once
/// \file spsc_ring.h
/// A bounded single-producer single-consumer queue on preallocated slots: the lock-free hand-off from the
/// control loop to the thread that writes and draws (RunOutput). The producer fills the slot back() gives
/// and publishes it with push(); the consumer reads front() and releases it with pop(). Slots are reused in
/// place, so a slot holding an image keeps its buffer: once every slot has been used, nothing allocates.
/// Written by hand: Boost.Lockfree's spsc_queue copies elements in and out (an image per copy), and no
/// Debian library offers in-place slots.

#include <atomic>
#include <cstddef>
#include <vector>

namespace clearview::app {

template <class T>
class SpscRing {
 public:
  /// Room for `capacity` elements (one more slot is kept free to tell full from empty).
  explicit SpscRing(std::size_t capacity) : slots_(capacity + 1) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const { return slots_.size() - 1; }

  /// Producer: the slot to fill next, or null when the ring is full.
  T* back() {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (next(tail) == head_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[tail];
  }
  /// Producer: publishes the slot back() gave.
  void push() { tail_.store(next(tail_.load(std::memory_order_relaxed)), std::memory_order_release); }

  /// Consumer: the oldest published element, or null when there is none.
  T* front() {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head == tail_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[head];
  }
  /// Consumer: releases the slot front() gave to the producer.
  void pop() { head_.store(next(head_.load(std::memory_order_relaxed)), std::memory_order_release); }

 private:
  std::size_t next(std::size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }

  std::vector<T> slots_;
  alignas(64) std::atomic<std::size_t> head_{0};  ///< next slot to read (written by the consumer)
  alignas(64) std::atomic<std::size_t> tail_{0};  ///< next slot to fill (written by the producer)
};

}  // namespace clearview::app
