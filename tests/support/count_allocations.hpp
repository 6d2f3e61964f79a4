#pragma once
// Counts global allocations so a test can show that an evaluation makes none.
// Replaces the global operator new/delete: include it in one translation unit
// of a test executable only. (GCC flags malloc/free inside replaced operator
// new/delete as a mismatch once it inlines them into a new/delete pair; here
// they match by design.)
#include <atomic>
#include <cstdlib>
#include <new>

namespace knitcal::testing {
inline std::atomic<long> g_allocations{0};
}  // namespace knitcal::testing

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  ++knitcal::testing::g_allocations;
  if (void* ptr = std::malloc(n ? n : 1)) return ptr;
  throw std::bad_alloc();
}
void operator delete(void* ptr) noexcept { std::free(ptr); }
void operator delete(void* ptr, std::size_t) noexcept { std::free(ptr); }
#pragma GCC diagnostic pop
