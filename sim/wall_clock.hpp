#pragma once
// Wall-clock timing for the solver and protocol statistics.
#include <chrono>

namespace knitcal {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace knitcal
