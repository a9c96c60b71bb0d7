// Receive memory of an LCM 1.3.1 udpm process, made resident once at start (issue 10 item 6).
//
// LCM's udpm provider takes, at the first subscription, a 200 kB receive ring and 2000 packet
// records (~288 kB) from malloc. The ring is a single allocation above glibc's mmap threshold, so
// it is its own mapping whose pages become resident only when a packet is first written there:
// the ring restarts at offset 0 whenever the receive queue drains, so its resident part is the
// deepest receive backlog the process has met (+ 64 kB, LCM zeroes the last byte of a 64 kB slot
// per packet). On a loaded machine a long run keeps setting new records, so RSS crept up by the
// ring's pages long after warm-up (24 h soak: logger +1.02 %, launcher +1.74 % in session 3, a
// dynamics +1.02 % in another run) while the heap in use stayed flat (heaptrack, 12 h of sim:
// logger +3 B, launcher +0 B after the first 25 %); smaps put all of the logger's and the
// launcher's growth in that one mapping, whose pages hold LCM packets (ring records).
//
// reserveReceiveMemory() gives that memory to the process up front: one malloc arena (LCM's
// receive thread allocates a new, 1.5x larger ring when a backlog overflows the ring; with its
// own arena that ring would again be fresh, lazily resident memory), allocations below
// kHeapBelowBytes from the heap rather than from mappings of their own, no trimming of the
// heap's free top, and a block of reserve_bytes written once and freed: LCM's ring, its records
// and one overflow ring are then carved from pages that are already resident. LcmNode's
// constructor calls it once per process, before its first subscription (LCM allocates the ring
// at the first subscribe or getFileno). Process-wide: the heap keeps what it frees (up to
// 64 MB), which a long-running process with a steady working set wants anyway.
#pragma once

#include <cstddef>

namespace attsim {

// [B] LCM's ring (204,800) + 2000 records x 144 B (288,000) + one overflow ring (307,200) +
// slack for what is allocated between the reservation and the first subscription.
constexpr std::size_t kReceiveReserveBytes = 1024 * 1024;

// Returns false when glibc refused a setting (then nothing is reserved; the run goes on).
bool reserveReceiveMemory(std::size_t reserve_bytes = kReceiveReserveBytes);

}  // namespace attsim
