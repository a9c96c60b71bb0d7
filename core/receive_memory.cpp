#include "core/receive_memory.hpp"

#include <malloc.h>
#include <unistd.h>

#include <cstdlib>

namespace attsim {
namespace {
// [B] allocations below this come from the heap: LCM's 200 kB ring included (glibc's default
// threshold is 128 kB, raised on the fly only after a mapped block is freed).
constexpr int kHeapBelowBytes = 2 * 1024 * 1024;
// [B] the heap's free top is given back to the kernel only above this (default 128 kB would
// return the reservation at once).
constexpr int kTrimAboveBytes = 64 * 1024 * 1024;
}  // namespace

bool reserveReceiveMemory(std::size_t reserve_bytes) {
  if (mallopt(M_ARENA_MAX, 1) != 1) return false;
  if (mallopt(M_MMAP_THRESHOLD, kHeapBelowBytes) != 1) return false;
  if (mallopt(M_TRIM_THRESHOLD, kTrimAboveBytes) != 1) return false;
  auto* block = static_cast<volatile char*>(std::malloc(reserve_bytes));
  if (block == nullptr) return false;
  const long page = sysconf(_SC_PAGESIZE);
  const std::size_t step = page > 0 ? static_cast<std::size_t>(page) : 4096;
  // One write per page makes it resident (volatile: the compiler may not drop the writes).
  for (std::size_t offset = 0; offset < reserve_bytes; offset += step) block[offset] = 0;
  block[reserve_bytes - 1] = 0;
  std::free(const_cast<char*>(block));
  return true;
}

}  // namespace attsim
