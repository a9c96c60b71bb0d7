#include "logger/sequence_tracker.hpp"

#include <algorithm>
#include <iterator>

namespace attsim::logger {

SequenceTracker::Verdict SequenceTracker::observe(const std::string& channel,
                                                  std::int64_t publisher_id, std::int64_t seq,
                                                  std::int64_t sim_utime, bool scheduled) {
  auto [it, inserted] = streams_.try_emplace(Key(channel, publisher_id));
  StreamStats& stream = it->second;
  if (inserted) {
    stream.scheduled = scheduled;
    stream.first_seq = owed_from_seq0_ ? 0 : seq;
    stream.next_contiguous = stream.first_seq;
  }
  if (seq < stream.next_contiguous || stream.early.count(seq) != 0) {
    ++stream.duplicates;
    return Verdict::kDuplicate;
  }
  ++stream.received;
  stream.latest_sim_utime = std::max(stream.latest_sim_utime, sim_utime);
  if (seq > stream.highest_seq) {
    // Every seq between the previous highest (or the owed start) and this one is a new hole.
    const std::int64_t previous_top = std::max(stream.highest_seq, stream.next_contiguous - 1);
    stream.gaps_detected += std::max<std::int64_t>(0, seq - previous_top - 1);
    stream.highest_seq = seq;
  }
  if (seq == stream.next_contiguous) {
    stream.complete_sim_utime = std::max(stream.complete_sim_utime, sim_utime);
    ++stream.next_contiguous;
    drainEarly(stream);
  } else {
    stream.early.emplace(seq, sim_utime);
  }
  return Verdict::kNew;
}

void SequenceTracker::drainEarly(StreamStats& stream) {
  while (!stream.early.empty() && stream.early.begin()->first == stream.next_contiguous) {
    stream.complete_sim_utime = std::max(stream.complete_sim_utime, stream.early.begin()->second);
    stream.early.erase(stream.early.begin());
    ++stream.next_contiguous;
  }
}

void SequenceTracker::giveUpFront(const Key& key) {
  StreamStats* stream = find(key);
  if (stream == nullptr || stream->early.empty()) return;
  const std::int64_t resume = stream->early.begin()->first;
  stream->lost += resume - stream->next_contiguous;
  stream->next_contiguous = resume;
  drainEarly(*stream);
}

StreamStats* SequenceTracker::find(const Key& key) {
  auto it = streams_.find(key);
  return it == streams_.end() ? nullptr : &it->second;
}

std::int64_t SequenceTracker::totalGapsDetected() const {
  std::int64_t total = 0;
  for (const auto& [key, stream] : streams_) total += stream.gaps_detected;
  return total;
}
std::int64_t SequenceTracker::totalMissingNow() const {
  std::int64_t total = 0;
  for (const auto& [key, stream] : streams_) total += stream.missingNow();
  return total;
}
std::int64_t SequenceTracker::totalLost() const {
  std::int64_t total = 0;
  for (const auto& [key, stream] : streams_) total += stream.lost;
  return total;
}
std::int64_t SequenceTracker::totalDuplicates() const {
  std::int64_t total = 0;
  for (const auto& [key, stream] : streams_) total += stream.duplicates;
  return total;
}

std::int64_t SequenceTracker::completeSimUtime() const {
  // Per channel only the newest publisher_id counts: a restarted publisher retires its old
  // stream, which will never advance again.
  std::int64_t complete = -1;
  bool any = false;
  for (auto it = streams_.begin(); it != streams_.end(); ++it) {
    auto next = std::next(it);
    if (next != streams_.end() && next->first.first == it->first.first) continue;
    const StreamStats& stream = it->second;
    if (!stream.scheduled) continue;
    if (stream.complete_sim_utime < 0) return -1;
    complete = any ? std::min(complete, stream.complete_sim_utime) : stream.complete_sim_utime;
    any = true;
  }
  return any ? complete : -1;
}

}  // namespace attsim::logger
