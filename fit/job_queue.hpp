// The fitter's scheduler: a batch of simulation runs on a few threads, some
// waiting for an earlier one (a perturbed run that follows its centre's
// recorded solves), and none started once their batch is known to be lost.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace knitcal {

struct QueuedJob {
  // Wait for this earlier job of the batch to finish first (−1: none).
  int after = -1;
  // A centre run: if it fails, the batch's point cannot be scored, so no
  // job that is not a centre starts after that (they would be wasted:
  // minutes each on a 12 × 12 swatch). Centres still run, so that every
  // target's failure is known.
  bool centre = false;
};

enum class JobOutcome { Ran, Failed, Skipped };

// Runs run(i) for every job on `threads` threads (each then limited to one
// OpenMP thread: two runs side by side use two cores better than one run's
// parallel assembly); run(i) returns whether the job failed. Jobs start in
// order, each once its `after` is done. A job not yet started is skipped
// when its `after` failed or was skipped, or when a centre has failed. If
// run(i) throws, no further job starts and the first exception is rethrown
// once the running ones end. Throws std::logic_error for an `after` that is
// not an earlier job.
std::vector<JobOutcome> run_queue(const std::vector<QueuedJob>& jobs, int threads,
                                  const std::function<bool(std::size_t)>& run);

}  // namespace knitcal
