// Counts every heap allocation of the test binary, so a test can check that a hot path allocates
// nothing ("Hot paths allocate nothing after construction", architecture.md).
//
// The whole set of replaceable global allocation and deallocation functions ([new.delete]) is
// replaced here, consistently: every form of operator new (plain, array, nothrow, aligned, aligned
// nothrow) allocates with std::malloc or std::aligned_alloc, and every form of operator delete
// (plain, array, sized, nothrow, aligned, aligned sized) frees with std::free. Replacing only some
// of them would pair the library's operator new with this file's delete (or the reverse), which
// AddressSanitizer rightly reports as alloc-dealloc-mismatch (it did: std::stable_sort's temporary
// buffer, allocated with the nothrow form).
#include "tests/support/allocation_counter.h"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {

std::atomic<std::size_t> allocations{0};
std::atomic<std::size_t> allocated_bytes{0};

// Plain allocation; nullptr on failure.
void* Allocate(std::size_t size) noexcept {
  allocations.fetch_add(1, std::memory_order_relaxed);
  allocated_bytes.fetch_add(size, std::memory_order_relaxed);
  return std::malloc(size == 0 ? 1 : size);
}

// Over-aligned allocation; nullptr on failure. std::aligned_alloc wants a size that is a multiple
// of the alignment (a power of two by the standard's precondition on std::align_val_t).
void* AllocateAligned(std::size_t size, std::align_val_t alignment) noexcept {
  allocations.fetch_add(1, std::memory_order_relaxed);
  allocated_bytes.fetch_add(size, std::memory_order_relaxed);
  const std::size_t align = static_cast<std::size_t>(alignment);
  if (size == 0) size = 1;
  const std::size_t rounded = (size + align - 1) / align * align;
  if (rounded < size) return nullptr;  // wrapped around
  return std::aligned_alloc(align, rounded);
}

// The throwing forms loop on the new-handler as [new.delete.single] asks.
void* AllocateOrThrow(std::size_t size) {
  for (;;) {
    if (void* p = Allocate(size)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void* AllocateAlignedOrThrow(std::size_t size, std::align_val_t alignment) {
  for (;;) {
    if (void* p = AllocateAligned(size, alignment)) return p;
    std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

}  // namespace

void* operator new(std::size_t size) { return AllocateOrThrow(size); }
void* operator new[](std::size_t size) { return AllocateOrThrow(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return Allocate(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return Allocate(size); }
void* operator new(std::size_t size, std::align_val_t alignment) {
  return AllocateAlignedOrThrow(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment) {
  return AllocateAlignedOrThrow(size, alignment);
}
void* operator new(std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return AllocateAligned(size, alignment);
}
void* operator new[](std::size_t size, std::align_val_t alignment, const std::nothrow_t&) noexcept {
  return AllocateAligned(size, alignment);
}

void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }

namespace longhaul::testing {

std::size_t AllocationCount() { return allocations.load(std::memory_order_relaxed); }
std::size_t AllocatedBytes() { return allocated_bytes.load(std::memory_order_relaxed); }

}  // namespace longhaul::testing
