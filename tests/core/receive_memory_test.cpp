// reserveReceiveMemory (core/receive_memory.hpp): what LCM 1.3.1's udpm receive path allocates
// at the first subscription (a 204,800 B ring, 2000 packet records) and on a ring overflow (a
// 1.5x ring, from its receive thread) must be resident before anything is written to it, so the
// process's RSS no longer grows with the deepest receive backlog it meets. Checked with mincore
// on allocations of those sizes. Without the reservation (a forked child, so that this process's
// allocator settings do not leak into it) the ring-sized allocation is not resident: the test
// tells the two apart.
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <thread>
#include <vector>

#include "core/receive_memory.hpp"

namespace {

constexpr std::size_t kLcmRingBytes = 200 * 1024;              // LCM_RINGBUF_SIZE
constexpr std::size_t kLcmOverflowRingBytes = 300 * 1024;      // 1.5 x, on an overflow
constexpr std::size_t kLcmRecordBytes = 136;                   // sizeof(lcm_buf_t), x86-64
constexpr int kLcmRecords = 2000;                              // LCM_DEFAULT_RECV_BUFS

// Pages of [p, p + size) that are resident, and how many pages there are.
std::pair<std::size_t, std::size_t> residentPages(const void* p, std::size_t size) {
  const auto page = static_cast<std::uintptr_t>(sysconf(_SC_PAGESIZE));
  const auto begin = reinterpret_cast<std::uintptr_t>(p) & ~(page - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(p) + size + page - 1) & ~(page - 1);
  std::vector<unsigned char> flags((end - begin) / page);
  if (mincore(reinterpret_cast<void*>(begin), end - begin, flags.data()) != 0) return {0, 0};
  std::size_t resident = 0;
  for (unsigned char f : flags) resident += (f & 1U);
  return {resident, flags.size()};
}

}  // namespace

TEST(ReceiveMemory, WithoutTheReservationARingSizedAllocationIsNotResident) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    void* ring = std::malloc(kLcmRingBytes);
    const auto [resident, pages] = residentPages(ring, kLcmRingBytes);
    // More than half of the pages not resident: a mapping of its own, touched lazily.
    _exit(pages > 0 && 2 * resident < pages ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "the control case found the ring resident: this test "
                                       "cannot tell a reservation from none";
}

TEST(ReceiveMemory, LcmReceiveAllocationsAfterTheReservationAreAlreadyResident) {
  ASSERT_TRUE(attsim::reserveReceiveMemory());
  // First subscription: the ring and the records, from the main thread.
  void* ring = std::malloc(kLcmRingBytes);
  ASSERT_NE(ring, nullptr);
  const auto [ring_resident, ring_pages] = residentPages(ring, kLcmRingBytes);
  EXPECT_EQ(ring_resident, ring_pages);
  std::vector<void*> records;
  for (int i = 0; i < kLcmRecords; ++i) records.push_back(std::calloc(1, kLcmRecordBytes));
  for (void* record : records) {
    const auto [resident, pages] = residentPages(record, kLcmRecordBytes);
    ASSERT_EQ(resident, pages);
  }
  // An overflow: LCM's receive thread allocates the larger ring (same arena: resident too).
  void* overflow = nullptr;
  std::thread([&overflow] { overflow = std::malloc(kLcmOverflowRingBytes); }).join();
  ASSERT_NE(overflow, nullptr);
  const auto [overflow_resident, overflow_pages] = residentPages(overflow, kLcmOverflowRingBytes);
  EXPECT_EQ(overflow_resident, overflow_pages);
  std::free(overflow);
  for (void* record : records) std::free(record);
  std::free(ring);
}
