// Heap allocations of the whole test binary, for tests that show a hot path allocates nothing
// ("Hot paths allocate nothing after construction", architecture.md). Link
// tests/support/allocation_counter.cc into the test binary: it replaces operator new and delete
// (in its own translation unit, so that no inlined pair of them confuses the compiler's checks).
#pragma once

#include <cstddef>

namespace longhaul::testing {

// Heap allocations made by this process so far.
std::size_t AllocationCount();
// The bytes those asked for, in all (what was freed since is not subtracted): an upper bound of
// the heap a piece of code held at any one time while it ran.
std::size_t AllocatedBytes();

}  // namespace longhaul::testing
