// Per-stream sequence bookkeeping for a recorder: which header.seq numbers of each
// (channel, publisher_id) have been seen, which are missing, and up to which simulation time a
// stream is complete (every seq before it seen). No LCM, no I/O: the logger and `attsim log info`
// both use it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace attsim::logger {

struct StreamStats {
  std::int64_t first_seq = 0;            // [-] seq the stream was first owed from
  std::int64_t next_contiguous = 0;      // [-] every seq below this has been seen (or given up)
  std::int64_t highest_seq = -1;         // [-] highest seq seen
  std::int64_t received = 0;             // [-] distinct seq numbers seen
  std::int64_t duplicates = 0;           // [-] seq numbers seen again (resent copies, replays)
  std::int64_t gaps_detected = 0;        // [-] seq numbers that were missing when a later one came
  std::int64_t lost = 0;                 // [-] seq numbers given up on (never arrived)
  std::int64_t complete_sim_utime = -1;  // [us] sim time of seq next_contiguous - 1; -1: none yet
  std::int64_t latest_sim_utime = -1;    // [us] largest sim time seen
  std::map<std::int64_t, std::int64_t> early;  // seq -> sim_utime, seen above a hole
  bool scheduled = false;  // carries a simulation-time schedule (see isScheduledType)

  // seq numbers missing now (holes below highest_seq).
  std::int64_t missingNow() const {
    return highest_seq < next_contiguous
               ? 0
               : (highest_seq - next_contiguous + 1) - static_cast<std::int64_t>(early.size());
  }
};

class SequenceTracker {
 public:
  using Key = std::pair<std::string, std::int64_t>;  // (channel, publisher_id)
  enum class Verdict { kNew, kDuplicate };

  // owed_from_seq0: a stream first seen at seq > 0 is owed from 0 (its start is missing);
  // false: a stream starts at the first seq seen (a recorder started after the publisher).
  explicit SequenceTracker(bool owed_from_seq0 = false) : owed_from_seq0_(owed_from_seq0) {}

  // Records one message. kDuplicate when that seq of that stream was already seen.
  Verdict observe(const std::string& channel, std::int64_t publisher_id, std::int64_t seq,
                  std::int64_t sim_utime, bool scheduled);

  // Gives up the hole at the front of a stream: its missing seq numbers are counted lost and the
  // stream continues from the next seq seen.
  void giveUpFront(const Key& key);

  const std::map<Key, StreamStats>& streams() const { return streams_; }
  StreamStats* find(const Key& key);

  std::int64_t totalGapsDetected() const;
  std::int64_t totalMissingNow() const;  // holes still open
  std::int64_t totalLost() const;
  std::int64_t totalDuplicates() const;
  // min over scheduled streams of complete_sim_utime (-1 when there is none, or one has none).
  std::int64_t completeSimUtime() const;

 private:
  void drainEarly(StreamStats& stream);
  bool owed_from_seq0_;
  std::map<Key, StreamStats> streams_;
};

}  // namespace attsim::logger
