// run.cpu_affinity's plan (tools/cpu_layout.hpp): which CPUs each process of a run may use.
#include "tools/cpu_layout.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace {

using attsim::tools::CpuAffinity;
using attsim::tools::CpuLayout;
using attsim::tools::cpuListText;
using attsim::tools::isChainProcess;
using attsim::tools::parseCpuAffinity;
using attsim::tools::planCpuLayout;

using Cpus = std::vector<int>;
const std::vector<std::string> kChain{"dynamics", "gyro", "controller"};
const std::vector<std::string> kOthers{"logger", "star_tracker"};

TEST(CpuLayout, TwoCpusChainOnTheSecondEverythingElseOnTheFirst) {
  const CpuLayout layout = planCpuLayout({0, 1}, {kChain}, kOthers);
  for (const std::string& key : kChain) EXPECT_EQ(layout.cpus.at(key), Cpus{1}) << key;
  for (const std::string& key : kOthers) EXPECT_EQ(layout.cpus.at(key), Cpus{0}) << key;
  EXPECT_EQ(layout.cpus.size(), 5u);
  EXPECT_EQ(layout.description, "dynamics, gyro, controller on CPU 1; the others on CPU 0");
}

TEST(CpuLayout, MoreCpusLeaveEveryCpuButTheChainsToTheOthers) {
  const CpuLayout layout = planCpuLayout({0, 1, 2, 3}, {kChain}, kOthers);
  EXPECT_EQ(layout.cpus.at("gyro"), Cpus{3});
  EXPECT_EQ(layout.cpus.at("logger"), (Cpus{0, 1, 2}));
  EXPECT_EQ(layout.description, "dynamics, gyro, controller on CPU 3; the others on CPUs 0-2");
}

TEST(CpuLayout, TheLaunchersOwnCpusAreTheOnesUsed) {
  // Started under `taskset -c 2,5`: only those.
  const CpuLayout layout = planCpuLayout({2, 5}, {kChain}, kOthers);
  EXPECT_EQ(layout.cpus.at("controller"), Cpus{5});
  EXPECT_EQ(layout.cpus.at("star_tracker"), Cpus{2});
}

TEST(CpuLayout, NothingPinnedOnOneCpuOrWithoutAChain) {
  EXPECT_TRUE(planCpuLayout({0}, {kChain}, kOthers).cpus.empty());
  EXPECT_TRUE(planCpuLayout({}, {kChain}, kOthers).cpus.empty());
  const CpuLayout no_chain =
      planCpuLayout({0, 1}, {{}}, kOthers);  // controller, gyro, dynamics off
  EXPECT_TRUE(no_chain.cpus.empty());
  EXPECT_TRUE(no_chain.description.empty());
}

TEST(CpuLayout, SpacecraftChainsTakeTheLastCpusInTurn) {
  const std::vector<std::string> sc1{"sc1.dynamics", "sc1.gyro"};
  const std::vector<std::string> sc2{"sc2.dynamics", "sc2.controller"};
  const std::vector<std::string> sc3{"sc3.dynamics"};
  const std::vector<std::string> others{"logger", "sc1.star_tracker"};
  const CpuLayout three = planCpuLayout({0, 1, 2, 3}, {sc1, sc2, sc3}, others);
  EXPECT_EQ(three.cpus.at("sc1.gyro"), Cpus{3});
  EXPECT_EQ(three.cpus.at("sc2.controller"), Cpus{2});
  EXPECT_EQ(three.cpus.at("sc3.dynamics"), Cpus{1});
  EXPECT_EQ(three.cpus.at("logger"), Cpus{0});
  EXPECT_EQ(
      three.description,
      "sc3.dynamics on CPU 1; sc2.dynamics, sc2.controller on CPU 2; sc1.dynamics, sc1.gyro on "
      "CPU 3; the others on CPU 0");
  // As many chains as CPUs or more: the chains take every CPU in turn, the others run anywhere.
  const CpuLayout two = planCpuLayout({0, 1}, {sc1, sc2, sc3}, others);
  EXPECT_EQ(two.cpus.at("sc1.gyro"), Cpus{1});
  EXPECT_EQ(two.cpus.at("sc2.dynamics"), Cpus{0});
  EXPECT_EQ(two.cpus.at("sc3.dynamics"), Cpus{1});
  EXPECT_EQ(two.cpus.at("logger"), (Cpus{0, 1}));
  EXPECT_EQ(two.description,
            "sc2.dynamics, sc2.controller on CPU 0; sc1.dynamics, sc1.gyro, sc3.dynamics on CPU 1; "
            "the others on CPUs 0-1");
  // One spacecraft fewer than CPUs: one CPU stays the others'.
  const CpuLayout fewer = planCpuLayout({0, 1, 2}, {sc1, sc2}, others);
  EXPECT_EQ(fewer.cpus.at("sc1.dynamics"), Cpus{2});
  EXPECT_EQ(fewer.cpus.at("sc2.dynamics"), Cpus{1});
  EXPECT_EQ(fewer.cpus.at("logger"), Cpus{0});
}

TEST(CpuLayout, ChainMembersAndModes) {
  for (const char* name : {"dynamics", "gyro", "controller", "sc1.dynamics", "a.b.controller"})
    EXPECT_TRUE(isChainProcess(name)) << name;
  for (const char* name : {"logger", "star_tracker", "my_controller", "dynamics.extra", ""})
    EXPECT_FALSE(isChainProcess(name)) << name;
  EXPECT_EQ(parseCpuAffinity("auto"), CpuAffinity::Auto);
  EXPECT_EQ(parseCpuAffinity("none"), CpuAffinity::None);
  EXPECT_THROW(parseCpuAffinity("Auto"), std::invalid_argument);
  EXPECT_EQ(cpuListText({0, 1, 2, 5, 7, 8}), "0-2,5,7-8");
  EXPECT_EQ(cpuListText({3}), "3");
  EXPECT_EQ(cpuListText({}), "");
}

}  // namespace
