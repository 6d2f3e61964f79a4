#include "fit/job_queue.hpp"

#include <algorithm>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include <omp.h>

namespace knitcal {

std::vector<JobOutcome> run_queue(const std::vector<QueuedJob>& jobs, int threads,
                                  const std::function<bool(std::size_t)>& run) {
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].after >= static_cast<int>(i))
      throw std::logic_error("run_queue: job " + std::to_string(i) + " waits for job " +
                             std::to_string(jobs[i].after) + ", which is not before it");
  std::vector<JobOutcome> outcome(jobs.size(), JobOutcome::Ran);
  std::vector<char> started(jobs.size(), 0), done(jobs.size(), 0);
  bool centre_failed = false;
  std::mutex mutex;
  std::condition_variable finished;
  std::exception_ptr error;
  // Under the lock: the first job not started whose prerequisite is done
  // (skipping, as it goes, those the batch no longer needs); −1 when every
  // job has started or an exception stops the batch, −2 when the rest wait
  // for running ones.
  auto next_job = [&]() -> long {
    if (error) return -1;
    long next = -1;
    bool waiting = false, skipped = false;
    for (std::size_t i = 0; i < jobs.size() && next < 0; ++i) {
      if (started[i]) continue;
      const int a = jobs[i].after;
      if ((centre_failed && !jobs[i].centre) || (a >= 0 && done[a] && outcome[a] != JobOutcome::Ran)) {
        started[i] = done[i] = 1;
        outcome[i] = JobOutcome::Skipped;
        skipped = true;
      } else if (a < 0 || done[a]) {
        next = static_cast<long>(i);
      } else {
        waiting = true;
      }
    }
    // A skip may free jobs that another, waiting worker can take.
    if (skipped) finished.notify_all();
    return next >= 0 ? next : waiting ? -2 : -1;
  };
  auto worker = [&](bool limit_omp) {
    if (limit_omp) omp_set_num_threads(1);
    std::unique_lock<std::mutex> lock(mutex);
    while (true) {
      long i;
      while ((i = next_job()) == -2) finished.wait(lock);
      if (i < 0) return;
      started[i] = 1;
      lock.unlock();
      bool failed = false;
      std::exception_ptr failure;
      try {
        failed = run(static_cast<std::size_t>(i));
      } catch (...) {
        failure = std::current_exception();
        failed = true;
      }
      lock.lock();
      if (failure && !error) error = failure;
      if (failed) {
        outcome[i] = JobOutcome::Failed;
        if (jobs[i].centre) centre_failed = true;
      }
      done[i] = 1;
      finished.notify_all();
    }
  };
  const int n = std::max(1, std::min<int>(threads, static_cast<int>(jobs.size())));
  if (n == 1) {
    worker(false);
  } else {
    std::vector<std::thread> pool;
    for (int k = 0; k < n; ++k) pool.emplace_back(worker, true);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
  return outcome;
}

}  // namespace knitcal
