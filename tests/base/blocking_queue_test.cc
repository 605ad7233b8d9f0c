// Tests of BlockingQueue: FIFO order, the capacity as back-pressure (a full
// queue's Push waits for a Pop) or as a window of the newest items
// (PushDroppingOldest), Close ending the pushes while the pending items are
// still handed out, and many producers and consumers at once: every item
// exactly once, each producer's in its order, in bounded time.
#include "corral/base/blocking_queue.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace corral {
namespace {

using namespace std::chrono_literals;

TEST(BlockingQueue, ItemsComeOutInTheOrderTheyWentIn) {
  BlockingQueue<std::unique_ptr<int>> queue(BlockingQueue<std::unique_ptr<int>>::kUnbounded);
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(queue.Push(std::make_unique<int>(i)));
  EXPECT_EQ(queue.size(), 100u);
  for (int i = 0; i < 100; ++i) {
    std::optional<std::unique_ptr<int>> item = queue.Pop();
    ASSERT_TRUE(item && *item);
    EXPECT_EQ(**item, i);
  }
  EXPECT_EQ(queue.size(), 0u);
}

TEST(BlockingQueue, AFullQueuesPushWaitsForAPop) {
  BlockingQueue<int> queue(3);
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(queue.Push(i));
  std::atomic<bool> pushed{false};
  std::thread producer([&] {
    EXPECT_TRUE(queue.Push(3));
    pushed = true;
  });
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(pushed);
  EXPECT_EQ(queue.size(), 3u);
  EXPECT_EQ(queue.Pop(), 0);
  producer.join();
  EXPECT_TRUE(pushed);
  for (int i = 1; i <= 3; ++i) EXPECT_EQ(queue.Pop(), i);
}

TEST(BlockingQueue, AnEmptyQueuesPopWaitsForAPush) {
  BlockingQueue<int> queue(1);
  std::future<std::optional<int>> popped =
      std::async(std::launch::async, [&] { return queue.Pop(); });
  EXPECT_EQ(popped.wait_for(50ms), std::future_status::timeout);
  ASSERT_TRUE(queue.Push(42));
  EXPECT_EQ(popped.get(), 42);
}

TEST(BlockingQueue, PushDroppingOldestKeepsTheNewestAndCountsTheDropped) {
  BlockingQueue<int> queue(2);
  for (int i = 1; i <= 5; ++i) EXPECT_TRUE(queue.PushDroppingOldest(i));
  EXPECT_EQ(queue.dropped(), 3u);
  EXPECT_EQ(queue.Pop(), 4);
  EXPECT_EQ(queue.Pop(), 5);
  EXPECT_EQ(queue.size(), 0u);
}

TEST(BlockingQueue, CloseEndsThePushesAndThePendingItemsAreStillHandedOut) {
  BlockingQueue<int> queue(4);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(queue.Push(i));
  queue.Close();
  queue.Close();  // idempotent
  EXPECT_FALSE(queue.Push(9));
  EXPECT_FALSE(queue.PushDroppingOldest(9));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(queue.Pop(), i);
  EXPECT_EQ(queue.Pop(), std::nullopt);
  EXPECT_EQ(queue.Pop(), std::nullopt);
}

TEST(BlockingQueue, CloseWakesAWaitingPushAndAWaitingPop) {
  BlockingQueue<int> full(1), empty(1);
  ASSERT_TRUE(full.Push(0));
  std::future<bool> push = std::async(std::launch::async, [&] { return full.Push(1); });
  std::future<std::optional<int>> pop = std::async(std::launch::async, [&] { return empty.Pop(); });
  std::this_thread::sleep_for(20ms);
  full.Close();
  empty.Close();
  ASSERT_EQ(push.wait_for(10s), std::future_status::ready);
  ASSERT_EQ(pop.wait_for(10s), std::future_status::ready);
  EXPECT_FALSE(push.get());
  EXPECT_EQ(pop.get(), std::nullopt);
  EXPECT_EQ(full.Pop(), 0);  // what was queued before Close
}

// A worker that finishes its pending work after the producer has closed the
// queue, as a recorder writing its last frames does.
TEST(BlockingQueue, AWorkerDrainsThePendingWorkAfterClose) {
  BlockingQueue<int> queue(BlockingQueue<int>::kUnbounded);
  std::vector<int> done;
  std::thread worker([&] {
    while (std::optional<int> job = queue.Pop()) {
      std::this_thread::sleep_for(1ms);
      done.push_back(*job);
    }
  });
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(queue.Push(i));
  queue.Close();
  worker.join();
  ASSERT_EQ(done.size(), 20u);
  for (int i = 0; i < 20; ++i) EXPECT_EQ(done[static_cast<size_t>(i)], i);
}

TEST(BlockingQueueDeathTest, ACapacityOfZeroIsABug) {
  EXPECT_DEATH(BlockingQueue<int>(0), "at least one item");
}

// 8 producers of 5000 items each through a queue of 4 to 3 consumers: each
// item arrives exactly once, each consumer sees a producer's items in the
// order pushed, and the whole run ends within its time bound.
TEST(BlockingQueue, ManyProducersAndConsumersLoseNothingAndKeepEachProducersOrder) {
  constexpr int kProducers = 8, kItems = 5000, kConsumers = 3;
  struct Item {
    int producer = 0, index = 0;
  };
  BlockingQueue<Item> queue(4);
  std::vector<std::vector<Item>> received(kConsumers);
  auto run = [&] {
    std::vector<std::thread> consumers, producers;
    for (int c = 0; c < kConsumers; ++c) {
      consumers.emplace_back([&, c] {
        while (std::optional<Item> item = queue.Pop())
          received[static_cast<size_t>(c)].push_back(*item);
      });
    }
    for (int p = 0; p < kProducers; ++p) {
      producers.emplace_back([&, p] {
        for (int i = 0; i < kItems; ++i) EXPECT_TRUE(queue.Push({p, i}));
      });
    }
    for (std::thread& t : producers) t.join();
    queue.Close();
    for (std::thread& t : consumers) t.join();
  };
  std::future<void> done = std::async(std::launch::async, run);
  ASSERT_EQ(done.wait_for(60s), std::future_status::ready) << "deadlock or starvation";
  done.get();
  std::vector<int> count(kProducers * kItems, 0);
  for (const std::vector<Item>& items : received) {
    std::vector<int> last(kProducers, -1);
    for (const Item& item : items) {
      ++count[static_cast<size_t>(item.producer * kItems + item.index)];
      EXPECT_GT(item.index, last[static_cast<size_t>(item.producer)]);
      last[static_cast<size_t>(item.producer)] = item.index;
    }
  }
  EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int n) { return n == 1; }));
}

}  // namespace
}  // namespace corral
