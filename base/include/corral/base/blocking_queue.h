// A queue between threads: producers push, consumers pop, each waiting while
// the queue is full or empty; Close() ends the pushes and lets the consumers
// drain what is queued.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <limits>
#include <mutex>
#include <optional>
#include <utility>

#include "corral/base/check.h"

namespace corral {

// A FIFO of at most `capacity` items, safe for any number of producer and
// consumer threads. Items come out in the order they went in.
template <typename T>
class BlockingQueue {
 public:
  // A capacity that never makes Push wait (a writer that must keep every item).
  static constexpr size_t kUnbounded = std::numeric_limits<size_t>::max();

  // Aborts when capacity is 0.
  explicit BlockingQueue(size_t capacity) : capacity_(capacity) {
    CORRAL_CHECK(capacity >= 1, "a queue holds at least one item");
  }
  BlockingQueue(const BlockingQueue&) = delete;
  BlockingQueue& operator=(const BlockingQueue&) = delete;

  // Adds `item` at the back, waiting while the queue is full (back-pressure
  // on the producer). False, and the item discarded, once the queue is
  // closed, also when Close() ends the wait.
  bool Push(T item) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return closed_ || items_.size() < capacity_; });
    if (closed_) return false;
    items_.push_back(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // Adds `item` at the back without waiting: a full queue first discards its
  // front (oldest) item, counted in dropped(). False, and the item
  // discarded, once the queue is closed.
  bool PushDroppingOldest(T item) {
    std::unique_lock lock(mutex_);
    if (closed_) return false;
    if (items_.size() == capacity_) {
      items_.pop_front();
      ++dropped_;
    }
    items_.push_back(std::move(item));
    lock.unlock();
    not_empty_.notify_one();
    return true;
  }

  // Takes the front item, waiting while the queue is empty and open.
  // Nothing once the queue is closed and empty.
  std::optional<T> Pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (items_.empty()) return std::nullopt;
    std::optional<T> item(std::move(items_.front()));
    items_.pop_front();
    lock.unlock();
    not_full_.notify_one();
    return item;
  }

  // Ends the pushes: every Push from now on (and any waiting) returns false;
  // Pop hands out what is queued, then nothing. Idempotent.
  void Close() {
    {
      std::lock_guard lock(mutex_);
      closed_ = true;
    }
    not_full_.notify_all();
    not_empty_.notify_all();
  }

  size_t capacity() const { return capacity_; }
  // Items queued now.
  size_t size() const {
    std::lock_guard lock(mutex_);
    return items_.size();
  }
  // Items PushDroppingOldest has discarded so far.
  size_t dropped() const {
    std::lock_guard lock(mutex_);
    return dropped_;
  }

 private:
  const size_t capacity_;
  mutable std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
  std::deque<T> items_;
  bool closed_ = false;
  size_t dropped_ = 0;
};

}  // namespace corral
