#include "tools/log_replay.hpp"

#include <chrono>
#include <lcm/lcm-cpp.hpp>
#include <regex>
#include <stdexcept>
#include <thread>

#include "logger/log_event_format.hpp"
#include "logger/log_file.hpp"

namespace attsim::tools {

ReplayResult replayLog(const ReplayOptions& options) {
  const std::regex channel_regex(options.channel_regex, std::regex::extended);
  logger::LogFileReader reader(options.log_path);
  lcm::LCM lcm(options.lcm_url);
  if (!lcm.good()) throw std::runtime_error("LCM could not start on '" + options.lcm_url + "'");
  const bool paced = !options.fast && options.speed > 0.0;
  using Clock = std::chrono::steady_clock;
  const Clock::time_point wall_start = Clock::now();
  bool have_first = false;
  std::int64_t first_timestamp = 0;
  ReplayResult result;
  logger::LoggedEvent event;
  while (reader.next(&event)) {
    bool keep = std::regex_match(event.channel, channel_regex);
    if (keep && (options.from_sim_s || options.to_sim_s)) {
      logger::PayloadHeader header;
      keep = logger::peekAttsimHeader(event.data.data(), event.data.size(), &header);
      const double sim_s = static_cast<double>(header.sim_utime) * 1e-6;
      if (keep && options.from_sim_s && sim_s < *options.from_sim_s) keep = false;
      if (keep && options.to_sim_s && sim_s > *options.to_sim_s) keep = false;
    }
    if (!keep) {
      ++result.skipped;
      continue;
    }
    if (paced) {
      if (!have_first) {
        first_timestamp = event.timestamp;
        have_first = true;
      }
      // Absolute deadlines from the first published event: no drift over a long log.
      const double offset_s =
          static_cast<double>(event.timestamp - first_timestamp) * 1e-6 / options.speed;
      std::this_thread::sleep_until(wall_start + std::chrono::duration_cast<Clock::duration>(
                                                     std::chrono::duration<double>(offset_s)));
    }
    if (lcm.publish(event.channel, event.data.data(),
                    static_cast<unsigned int>(event.data.size())) != 0) {
      throw std::runtime_error("publish failed on " + event.channel);
    }
    ++result.published;
  }
  result.wall_s = std::chrono::duration<double>(Clock::now() - wall_start).count();
  return result;
}

}  // namespace attsim::tools
