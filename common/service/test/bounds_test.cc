// The service-side bounds: a full WorkQueue answers the task it drops
// (on_drop runs, nothing vanishes), and EpisodeActivity caps the episodes a
// stage holds and hands back the idle ones.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "common/service/episode_activity.h"
#include "common/service/work_queue.h"

namespace lamem::service {
namespace {

TEST(WorkQueue, AnOverflowRunsTheDroppedTasksAnswer) {
  WorkQueue q(2);
  std::mutex mu;
  std::condition_variable cv;
  bool release = false, started = false;
  // Block the worker so the queue fills.
  q.Post([&] {
    std::unique_lock<std::mutex> lock(mu);
    started = true;
    cv.notify_all();
    cv.wait(lock, [&] { return release; });
  });
  {
    std::unique_lock<std::mutex> lock(mu);
    cv.wait(lock, [&] { return started; });
  }
  std::atomic<int> ran{0}, answered{0};
  int accepted = 0;
  for (int i = 0; i < 5; ++i) accepted += q.Post([&] { ++ran; }, [&] { ++answered; });
  EXPECT_EQ(accepted, 2);  // the first two fit; each later one pushed out the oldest
  EXPECT_EQ(answered.load(), 3);
  {
    std::lock_guard<std::mutex> lock(mu);
    release = true;
  }
  cv.notify_all();
  for (int i = 0; i < 200 && ran.load() < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(ran.load(), 2);
  EXPECT_EQ(ran.load() + answered.load(), 5) << "every task either ran or was answered";
}

TEST(EpisodeActivity, CapsNewEpisodesAndExpiresIdleOnes) {
  using C = EpisodeActivity::Clock;
  EpisodeActivity a(2, std::chrono::seconds(10));
  const C::time_point t0 = C::now();
  EXPECT_TRUE(a.Touch(1, t0).ok());
  EXPECT_TRUE(a.Touch(2, t0).ok());
  Status s = a.Touch(3, t0);
  EXPECT_EQ(s.code(), ErrorCode::kResourceExhausted);
  EXPECT_NE(s.message().find("--max-open-episodes"), std::string::npos);
  EXPECT_TRUE(a.Touch(2, t0 + std::chrono::seconds(8)).ok());  // a known one is never refused
  EXPECT_TRUE(a.Expired(t0 + std::chrono::seconds(9)).empty());
  EXPECT_EQ(a.Expired(t0 + std::chrono::seconds(11)), std::vector<int64_t>{1});
  EXPECT_TRUE(a.Touch(3, t0 + std::chrono::seconds(11)).ok());  // room again
  a.Forget(2);
  EXPECT_EQ(a.size(), 1u);
  EpisodeActivity never(1, std::chrono::seconds(0));
  EXPECT_TRUE(never.Touch(1, t0).ok());
  EXPECT_TRUE(never.Expired(t0 + std::chrono::hours(100)).empty());
}

}  // namespace
}  // namespace lamem::service
