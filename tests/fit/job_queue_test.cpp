// The fitter's scheduler (fit/job_queue.hpp): order, prerequisites, and the
// runs it skips once a point is lost.
#include "fit/job_queue.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace knitcal {
namespace {

// One target: the centre (job 0) and two perturbed runs that follow it.
std::vector<QueuedJob> guided_batch() { return {{-1, true}, {0, false}, {0, false}}; }

TEST(JobQueue, PerturbedRunsWaitForTheirCentreAndFollowIt) {
  for (int threads : {1, 2}) {
    std::mutex m;
    std::vector<int> order;
    std::atomic<bool> centre_done{false};
    std::atomic<int> early{0};
    const auto outcome = run_queue(guided_batch(), threads, [&](std::size_t i) {
      if (i == 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the idle thread must wait, not start job 1
        centre_done = true;
      } else if (!centre_done) {
        ++early;
      }
      std::lock_guard<std::mutex> lock(m);
      order.push_back(static_cast<int>(i));
      return false;
    });
    EXPECT_EQ(early, 0) << threads << " threads";
    ASSERT_EQ(order.size(), 3u);
    EXPECT_EQ(order[0], 0);
    for (JobOutcome o : outcome) EXPECT_EQ(o, JobOutcome::Ran);
  }
}

TEST(JobQueue, AFailedCentreSkipsTheRunsThatFollowIt) {
  for (int threads : {1, 2}) {
    std::atomic<int> runs{0};
    const auto outcome = run_queue(guided_batch(), threads, [&](std::size_t i) {
      ++runs;
      return i == 0;  // the centre fails
    });
    EXPECT_EQ(runs, 1) << threads << " threads";
    EXPECT_EQ(outcome[0], JobOutcome::Failed);
    EXPECT_EQ(outcome[1], JobOutcome::Skipped);
    EXPECT_EQ(outcome[2], JobOutcome::Skipped);
  }
}

TEST(JobQueue, AFailedCentreSkipsOtherTargetsPerturbedRunsButNotTheirCentres) {
  // Two targets, plain differences: centres 0 and 1, then perturbed runs
  // (no prerequisite). On one thread they run in order, so once centre 0
  // has failed centre 1 still runs and the perturbed runs do not.
  const std::vector<QueuedJob> jobs{{-1, true}, {-1, true}, {-1, false}, {-1, false}, {1, false}};
  std::vector<std::size_t> ran;
  const auto outcome = run_queue(jobs, 1, [&](std::size_t i) {
    ran.push_back(i);
    return i == 0;
  });
  EXPECT_EQ(ran, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(outcome[1], JobOutcome::Ran);
  for (std::size_t i : {2u, 3u, 4u}) EXPECT_EQ(outcome[i], JobOutcome::Skipped) << i;
}

TEST(JobQueue, AFailedPerturbedRunSkipsNothingElse) {
  const std::vector<QueuedJob> jobs{{-1, true}, {0, false}, {0, false}, {-1, false}};
  std::atomic<int> runs{0};
  const auto outcome = run_queue(jobs, 2, [&](std::size_t i) {
    ++runs;
    return i == 1;
  });
  EXPECT_EQ(runs, 4);
  EXPECT_EQ(outcome[1], JobOutcome::Failed);
  EXPECT_EQ(outcome[2], JobOutcome::Ran);
}

TEST(JobQueue, AnExceptionStopsTheBatchAndIsRethrown) {
  std::vector<std::size_t> ran;
  const std::vector<QueuedJob> jobs{{-1, true}, {-1, false}, {-1, false}};
  EXPECT_THROW(run_queue(jobs, 1,
                         [&](std::size_t i) -> bool {
                           ran.push_back(i);
                           if (i == 1) throw std::runtime_error("solver exploded");
                           return false;
                         }),
               std::runtime_error);
  EXPECT_EQ(ran, (std::vector<std::size_t>{0, 1}));
}

// On two threads: job 0 throws while job 1 runs beside it. Job 1 finishes
// (its result is not torn down under it), no job starts after the
// exception, and run_queue rethrows it only once job 1 has ended. No job is
// a centre, so it is the exception, not a failed centre, that stops them.
TEST(JobQueue, AnExceptionOnOneThreadLetsTheOtherFinishAndStartsNothingMore) {
  const std::vector<QueuedJob> jobs(5, QueuedJob{-1, false});
  std::atomic<bool> both_started{false}, thrown{false}, second_finished{false};
  std::atomic<int> started{0};
  std::mutex m;
  std::vector<std::size_t> ran;
  try {
    run_queue(jobs, 2, [&](std::size_t i) -> bool {
      {
        std::lock_guard<std::mutex> lock(m);
        ran.push_back(i);
      }
      if (++started == 2) both_started = true;
      if (i == 0) {
        while (!both_started) std::this_thread::sleep_for(std::chrono::milliseconds(1));
        thrown = true;
        throw std::runtime_error("solver exploded");
      }
      // Still running when job 0 throws; long enough for its worker to
      // record the exception before this one asks for another job.
      while (!thrown) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      second_finished = true;
      return false;
    });
    ADD_FAILURE() << "no exception rethrown";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "solver exploded");
    EXPECT_TRUE(second_finished);
  }
  std::sort(ran.begin(), ran.end());
  EXPECT_EQ(ran, (std::vector<std::size_t>{0, 1}));
}

TEST(JobQueue, APrerequisiteThatIsNotEarlierIsALogicError) {
  EXPECT_THROW(run_queue({{1, false}, {-1, true}}, 1, [](std::size_t) { return false; }), std::logic_error);
  EXPECT_THROW(run_queue({{0, false}}, 1, [](std::size_t) { return false; }), std::logic_error);
}

}  // namespace
}  // namespace knitcal
