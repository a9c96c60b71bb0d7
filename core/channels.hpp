// The channel names of the bus (README "Channels", DESIGN.md §3), before the --prefix:
// LcmNode::channelName() or the caller prepends it.
#pragma once

#include <array>

namespace attsim::channels {

inline constexpr const char* kAttTruth = "ATT_TRUTH";          // attitude_truth_t, dynamics
inline constexpr const char* kGyro = "GYRO";                   // gyro_t, attsim-gyro
inline constexpr const char* kStarTracker = "STAR_TRACKER";    // star_tracker_t
inline constexpr const char* kActuatorCmd = "ACTUATOR_CMD";    // actuator_command_t, controller
inline constexpr const char* kAttEstimate = "ATT_ESTIMATE";    // attitude_estimate_t, controller
inline constexpr const char* kAttReference = "ATT_REFERENCE";  // attitude_reference_t, controller
inline constexpr const char* kSimCommand = "SIM_COMMAND";      // sim_command_t, attsim cmd
inline constexpr const char* kSimControl = "SIM_CONTROL";      // sim_control_t, attsim cmd
inline constexpr const char* kResend = "RESEND";               // resend_request_t, any consumer
inline constexpr const char* kLogProgress = "LOG_PROGRESS";    // log_progress_t, logger
inline constexpr const char* kScenario = "ATTSIM_SCENARIO";    // scenario_t, logger (first event)
inline constexpr const char* kHeartbeat = "HEARTBEAT";         // heartbeat_t, every process

// The channels published on a simulation-time schedule, which their publishers keep for resends
// (the logger asks them all for their history after a restart).
inline constexpr std::array<const char*, 6> kScheduled = {
    kAttTruth, kGyro, kStarTracker, kActuatorCmd, kAttEstimate, kAttReference};

}  // namespace attsim::channels
