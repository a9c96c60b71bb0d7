// attsim-controller: MEKF (or truth pass-through) + guidance + quaternion feedback + wheel
// allocation on LCM (DESIGN.md §1, notes/protocol.md). The logic is ControllerCore
// (controller_config.hpp); the CLI, the bus and the clock-mode loop are runControllerProcess
// (controller_process.hpp, shared with attsim-simple-controller).
//
//   subscribes GYRO, STAR_TRACKER (ATT_TRUTH with controller.estimator: truth), SIM_COMMAND
//   publishes  ACTUATOR_CMD, ATT_ESTIMATE, ATT_REFERENCE at every control instant t_c = k T_ctrl
#include <spdlog/spdlog.h>

#include <memory>
#include <string>

#include "controller/controller_config.hpp"
#include "controller/controller_process.hpp"

namespace attsim {
namespace {

class MekfController : public ControllerLogic {
 public:
  explicit MekfController(const ControllerConfig& config) : core_(config) {}
  void onGyro(const GyroIncrement& sample) override { core_.onGyro(sample); }
  void onStarTracker(const StarTrackerMeasurement& measurement) override {
    core_.onStarTracker(measurement);
  }
  void onTruth(SimMicros sim_utime, const Quaternion& q_ib, const Vec3& omega_b) override {
    core_.onTruth(sim_utime, q_ib, omega_b);
  }
  void command(const GuidanceCommand& command) override { core_.command(command); }
  ControlStepOutput step(SimMicros t_c) override { return core_.step(t_c); }
  std::string stopSummary() const override {
    return ", " + std::to_string(core_.mekf().counters().rejected_outliers) +
           " star-tracker measurements gated out";
  }

 private:
  ControllerCore core_;
};

}  // namespace
}  // namespace attsim

int main(int argc, char** argv) {
  attsim::ControllerProgram program;
  program.name = "attsim-controller";
  program.description = "attsim-controller: attitude estimator, guidance and control over LCM";
  program.reads_truth = true;
  program.make = [](const attsim::ControllerConfig& config) {
    return std::make_unique<attsim::MekfController>(config);
  };
  try {
    return attsim::runControllerProcess(argc, argv, program);
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}
