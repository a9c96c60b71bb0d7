// run.cpu_affinity's plan (tools/cpu_layout.hpp): which CPUs each process of a run may use, and
// the claims that keep concurrent runs' chains apart.
#include "tools/cpu_layout.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "tests/support/temp_dir.hpp"

namespace {

using attsim::tools::chainCpusWanted;
using attsim::tools::CpuAffinity;
using attsim::tools::CpuClaims;
using attsim::tools::CpuLayout;
using attsim::tools::cpuListText;
using attsim::tools::isChainProcess;
using attsim::tools::parseCpuAffinity;
using attsim::tools::planCpuLayout;

using Cpus = std::vector<int>;
const std::vector<std::string> kChain{"dynamics", "gyro", "controller"};
const std::vector<std::string> kOthers{"logger", "star_tracker"};

TEST(CpuLayout, TwoCpusChainOnItsCpuEverythingElseOnTheOther) {
  const CpuLayout layout = planCpuLayout({0, 1}, {1}, {kChain}, kOthers);
  for (const std::string& key : kChain) EXPECT_EQ(layout.cpus.at(key), Cpus{1}) << key;
  for (const std::string& key : kOthers) EXPECT_EQ(layout.cpus.at(key), Cpus{0}) << key;
  EXPECT_EQ(layout.cpus.size(), 5u);
  EXPECT_EQ(layout.description, "dynamics, gyro, controller on CPU 1; the others on CPU 0");
  // Another run holds CPU 1: this one's chain on CPU 0, its others on CPU 1.
  const CpuLayout second = planCpuLayout({0, 1}, {0}, {kChain}, kOthers);
  EXPECT_EQ(second.cpus.at("gyro"), Cpus{0});
  EXPECT_EQ(second.cpus.at("logger"), Cpus{1});
}

TEST(CpuLayout, MoreCpusLeaveEveryCpuButTheChainsToTheOthers) {
  const CpuLayout layout = planCpuLayout({0, 1, 2, 3}, {3}, {kChain}, kOthers);
  EXPECT_EQ(layout.cpus.at("gyro"), Cpus{3});
  EXPECT_EQ(layout.cpus.at("logger"), (Cpus{0, 1, 2}));
  EXPECT_EQ(layout.description, "dynamics, gyro, controller on CPU 3; the others on CPUs 0-2");
}

TEST(CpuLayout, NothingPinnedWithoutAChainCpuOrWithoutAChain) {
  EXPECT_TRUE(planCpuLayout({0}, {}, {kChain}, kOthers).cpus.empty());
  EXPECT_TRUE(planCpuLayout({0, 1}, {}, {kChain}, kOthers).cpus.empty());
  const CpuLayout no_chain = planCpuLayout({0, 1}, {1}, {{}}, kOthers);  // all three disabled
  EXPECT_TRUE(no_chain.cpus.empty());
  EXPECT_TRUE(no_chain.description.empty());
}

TEST(CpuLayout, SpacecraftChainsTakeTheChainCpusInTurn) {
  const std::vector<std::string> sc1{"sc1.dynamics", "sc1.gyro"};
  const std::vector<std::string> sc2{"sc2.dynamics", "sc2.controller"};
  const std::vector<std::string> sc3{"sc3.dynamics"};
  const std::vector<std::string> others{"logger", "sc1.star_tracker"};
  const CpuLayout three = planCpuLayout({0, 1, 2, 3}, {3, 2, 1}, {sc1, {}, sc2, sc3}, others);
  EXPECT_EQ(three.cpus.at("sc1.gyro"), Cpus{3});
  EXPECT_EQ(three.cpus.at("sc2.controller"), Cpus{2});  // the spacecraft without a chain skipped
  EXPECT_EQ(three.cpus.at("sc3.dynamics"), Cpus{1});
  EXPECT_EQ(three.cpus.at("logger"), Cpus{0});
  EXPECT_EQ(
      three.description,
      "sc3.dynamics on CPU 1; sc2.dynamics, sc2.controller on CPU 2; sc1.dynamics, sc1.gyro on "
      "CPU 3; the others on CPU 0");
  // Every CPU a chain CPU: the chains take them in turn, the others run anywhere.
  const CpuLayout two = planCpuLayout({0, 1}, {1, 0}, {sc1, sc2, sc3}, others);
  EXPECT_EQ(two.cpus.at("sc1.gyro"), Cpus{1});
  EXPECT_EQ(two.cpus.at("sc2.dynamics"), Cpus{0});
  EXPECT_EQ(two.cpus.at("sc3.dynamics"), Cpus{1});
  EXPECT_EQ(two.cpus.at("logger"), (Cpus{0, 1}));
  EXPECT_EQ(two.description,
            "sc2.dynamics, sc2.controller on CPU 0; sc1.dynamics, sc1.gyro, sc3.dynamics on CPU 1; "
            "the others on CPUs 0-1");
}

TEST(CpuLayout, ChainCpusWantedLeaveOneCpuToTheOthersWhileTheyCan) {
  EXPECT_EQ(chainCpusWanted(0, 1), 0u);
  EXPECT_EQ(chainCpusWanted(1, 1), 0u);
  EXPECT_EQ(chainCpusWanted(2, 1), 1u);
  EXPECT_EQ(chainCpusWanted(2, 2), 2u);  // two spacecraft, two CPUs: a chain on each
  EXPECT_EQ(chainCpusWanted(2, 3), 2u);
  EXPECT_EQ(chainCpusWanted(8, 3), 3u);
  EXPECT_EQ(chainCpusWanted(8, 0), 0u);
}

TEST(CpuLayout, ConcurrentRunsClaimDifferentChainCpusUntilOneEnds) {
  const std::filesystem::path dir = attsim_test::freshTempDir("attsim_cpu_claims_");
  {
    CpuClaims first(dir.string());
    first.claimFromEnd({0, 1}, 1);
    EXPECT_EQ(first.held(), Cpus{1});
    CpuClaims second(dir.string());
    second.claimFromEnd({0, 1}, 1);
    EXPECT_EQ(second.held(), Cpus{0});  // CPU 1 is the first run's
    CpuClaims third(dir.string());
    third.claimFromEnd({0, 1}, 1);
    EXPECT_TRUE(third.held().empty());  // every CPU held: this run pins nothing
    EXPECT_TRUE(first.claim(1));        // a CPU it holds
  }
  CpuClaims after(dir.string());  // the others ended: their locks went with them
  after.claimFromEnd({0, 1, 2}, 2);
  EXPECT_EQ(after.held(), (Cpus{2, 1}));
  std::filesystem::remove_all(dir);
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
