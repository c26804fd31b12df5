// Lock-free hand-over between the loop thread and the I/O thread: one writer and one reader
// each, no allocation after construction, no system call, so the loop never waits on I/O.
#pragma once
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace sbs::rt {

// Latest wins: the writer fills back() and publishes it; the reader takes the newest published
// value (older unread ones are dropped). Three buffers, so neither side ever waits.
template <class T>
class Latest {
 public:
  Latest() = default;
  // Applies f to each of the three buffers (sizing them before the threads start).
  template <class F>
  void for_each(F f) {
    for (T& b : buf_) f(b);
  }
  // Writer side.
  T& back() { return buf_[back_]; }
  // Publishes back(); returns true if it replaced a value the reader never took.
  bool publish() {
    const uint8_t old = state_.exchange(uint8_t(back_ | kFresh), std::memory_order_acq_rel);
    back_ = old & kIndex;
    return (old & kFresh) != 0;
  }
  // Reader side: true if a newer value was published since the last take; front() holds it.
  bool take() {
    if (!(state_.load(std::memory_order_relaxed) & kFresh)) return false;
    front_ = state_.exchange(front_, std::memory_order_acq_rel) & kIndex;
    return true;
  }
  // Reader side: whether take() would find a newer value (it does not take it).
  bool fresh() const { return (state_.load(std::memory_order_acquire) & kFresh) != 0; }
  const T& front() const { return buf_[front_]; }
  T& front() { return buf_[front_]; }

 private:
  static constexpr uint8_t kIndex = 3, kFresh = 4;
  std::array<T, 3> buf_{};
  std::atomic<uint8_t> state_{1};  // index of the middle buffer, plus kFresh when unread
  uint8_t back_ = 0, front_ = 2;
};

// Bounded first-in first-out queue: push fails (the caller counts a drop) when full.
template <class T, size_t N>
class Ring {
  static_assert((N & (N - 1)) == 0, "N must be a power of two");

 public:
  bool push(const T& v) {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t - head_.load(std::memory_order_acquire) == N) return false;
    buf_[t & (N - 1)] = v;
    tail_.store(t + 1, std::memory_order_release);
    return true;
  }
  bool pop(T& v) {
    const size_t h = head_.load(std::memory_order_relaxed);
    if (h == tail_.load(std::memory_order_acquire)) return false;
    v = buf_[h & (N - 1)];
    head_.store(h + 1, std::memory_order_release);
    return true;
  }

 private:
  std::array<T, N> buf_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
};

}  // namespace sbs::rt
