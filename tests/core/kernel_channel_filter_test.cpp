// The kernel channel filter's BPF program, run by the kernel itself on an AF_UNIX datagram socket
// pair (no network: the program sees the datagram from its first byte, payload offset 0). What
// UDP adds (the 8-byte header before the payload) is tested with real LCM over udpm in
// tests/integration/kernel_channel_filter_test.cpp.
#include "core/kernel_channel_filter.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace attsim {
namespace {

std::string lcmShortDatagram(const std::string& channel, const std::string& payload,
                             const std::string& magic = "LC02") {
  std::string datagram = magic;
  datagram += std::string("\x00\x00\x00\x07", 4);  // sequence number
  datagram += channel;
  datagram += '\0';
  datagram += payload;
  return datagram;
}

// A socket pair whose receiving end carries the filter for channels.
class FilteredPair {
 public:
  explicit FilteredPair(const std::vector<std::string>& channels) {
    if (socketpair(AF_UNIX, SOCK_DGRAM, 0, fds_) != 0) throw std::runtime_error("socketpair");
    std::string error;
    attached_ = attachSocketFilter(fds_[1], channelFilterProgram(channels, 0), &error);
    error_ = error;
  }
  ~FilteredPair() {
    close(fds_[0]);
    close(fds_[1]);
  }
  FilteredPair(const FilteredPair&) = delete;
  FilteredPair& operator=(const FilteredPair&) = delete;

  bool attached() const { return attached_; }
  const std::string& error() const { return error_; }

  // True when the datagram came through whole.
  bool passes(const std::string& datagram) {
    if (send(fds_[0], datagram.data(), datagram.size(), 0) !=
        static_cast<ssize_t>(datagram.size())) {
      ADD_FAILURE() << "send failed";
      return false;
    }
    std::vector<char> buffer(datagram.size() + 16);
    const ssize_t got = recv(fds_[1], buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (got < 0) return false;
    EXPECT_EQ(std::string(buffer.data(), static_cast<std::size_t>(got)), datagram);
    return true;
  }

 private:
  int fds_[2] = {-1, -1};
  bool attached_ = false;
  std::string error_;
};

TEST(KernelChannelFilter, KeepsExactlyTheSubscribedChannels) {
  FilteredPair pair({"ATT_TRUTH", "SC1_GYRO", "RESEND"});
  ASSERT_TRUE(pair.attached()) << pair.error();
  EXPECT_TRUE(pair.passes(lcmShortDatagram("ATT_TRUTH", "payload")));
  EXPECT_TRUE(pair.passes(lcmShortDatagram("SC1_GYRO", std::string(300, 'x'))));
  EXPECT_TRUE(pair.passes(lcmShortDatagram("RESEND", "")));
  // Not subscribed: other channels, prefixes, extensions, other case, the name in the payload.
  EXPECT_FALSE(pair.passes(lcmShortDatagram("GYRO", "payload")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("ATT_TRUT", "payload")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("ATT_TRUTH_2", "payload")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("att_truth", "payload")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("X", "ATT_TRUTH")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("", "")));
}

TEST(KernelChannelFilter, KeepsWhatIsNotAnLcmShortMessage) {
  FilteredPair pair({"ATT_TRUTH"});
  ASSERT_TRUE(pair.attached()) << pair.error();
  // Fragments of a large message: only the first names its channel, so all of them are kept
  // (LCM reassembles and then drops a message nobody subscribes to).
  EXPECT_TRUE(pair.passes(lcmShortDatagram("GYRO", std::string(100, 'f'), "LC03")));
  // Not LCM, or too short to be: LCM counts and drops those itself, as without the filter.
  EXPECT_TRUE(pair.passes("GET / HTTP/1.0\r\n\r\n"));
  EXPECT_TRUE(pair.passes("LC02"));
  EXPECT_TRUE(pair.passes(std::string("LC02\x00\x00\x00", 7)));
  EXPECT_TRUE(pair.passes("x"));
}

TEST(KernelChannelFilter, ADatagramShorterThanALongerNameIsStillMatchedAgainstTheRest) {
  // A classic BPF load past the end of the packet ends the program with "drop": each name is
  // compared only after checking that the datagram can hold it, so a minimal datagram on a short
  // subscribed channel is not lost behind a longer name listed first.
  FilteredPair pair({"A_VERY_LONG_CHANNEL_NAME_INDEED", "A"});
  ASSERT_TRUE(pair.attached()) << pair.error();
  EXPECT_TRUE(pair.passes(lcmShortDatagram("A", "")));
  EXPECT_FALSE(pair.passes(lcmShortDatagram("B", "")));
  EXPECT_TRUE(pair.passes(lcmShortDatagram("A_VERY_LONG_CHANNEL_NAME_INDEED", "")));
}

TEST(KernelChannelFilter, EveryNameLengthUpToLcmsLimit) {
  // Names of 1..63 characters exercise every split of "name\0" into 4-, 2- and 1-byte loads.
  for (std::size_t length = 1; length <= 63; ++length) {
    std::string name;
    for (std::size_t i = 0; i < length; ++i) name += static_cast<char>('A' + (i * 7 + length) % 26);
    std::string last_changed = name;
    last_changed.back() = last_changed.back() == 'Z' ? 'Y' : 'Z';
    FilteredPair pair({name});
    ASSERT_TRUE(pair.attached()) << pair.error();
    EXPECT_TRUE(pair.passes(lcmShortDatagram(name, "p"))) << length;
    EXPECT_FALSE(pair.passes(lcmShortDatagram(last_changed, "p"))) << length;
    EXPECT_FALSE(pair.passes(lcmShortDatagram(name + "_", "p"))) << length;
    if (length > 1) {
      EXPECT_FALSE(pair.passes(lcmShortDatagram(name.substr(0, length - 1), "p"))) << length;
    }
  }
}

TEST(KernelChannelFilter, ProgramsOnlyForLiteralNames) {
  EXPECT_TRUE(isLiteralChannel("ATT_TRUTH"));
  EXPECT_TRUE(isLiteralChannel("sc-1/GYRO_2"));
  EXPECT_TRUE(isLiteralChannel(std::string(63, 'A')));
  EXPECT_FALSE(isLiteralChannel(std::string(64, 'A')));
  EXPECT_FALSE(isLiteralChannel(""));
  for (const char* pattern : {".*", "ATT_.*", "GYRO|ATT_TRUTH", "A+", "A?", "[AB]", "(A)", "A\\.B",
                              "^A$", "A{2}", "A B"}) {
    EXPECT_FALSE(isLiteralChannel(pattern)) << pattern;
  }
  EXPECT_THROW(channelFilterProgram({"GYRO", ".*"}, 0), std::invalid_argument);
  EXPECT_THROW(channelFilterProgram({}, 0), std::invalid_argument);
}

TEST(KernelChannelFilter, UdpmPortFromTheUrl) {
  EXPECT_EQ(udpmPort("udpm://239.255.76.67:7667?ttl=0"), 7667);
  EXPECT_EQ(udpmPort("udpm://239.255.76.68:7700"), 7700);
  EXPECT_EQ(udpmPort("udpm://"), 7667);
  EXPECT_EQ(udpmPort("udpm://?ttl=1"), 7667);
  EXPECT_EQ(udpmPort("udpm://239.255.76.67"), 0);            // LCM 1.3.1 leaves the port unset
  EXPECT_EQ(udpmPort("udpm://239.255.76.67:0x1df3"), 7667);  // LCM reads the port with base 0
  EXPECT_EQ(udpmPort("udpm://239.255.76.67:x"), 0);
  EXPECT_EQ(udpmPort("udpm://239.255.76.67:70000"), 0);
  EXPECT_EQ(udpmPort("memq://"), 0);
  EXPECT_EQ(udpmPort("file:///tmp/log.lcm"), 0);
}

}  // namespace
}  // namespace attsim
