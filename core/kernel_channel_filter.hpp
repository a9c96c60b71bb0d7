// A kernel socket filter for LCM's udpm receive socket: datagrams of channels a process does not
// subscribe to are dropped by the kernel instead of waking LCM's receive thread (issue 9).
//
// udpm delivers every datagram of the bus to every process. LCM 1.3.1's receive thread wakes for
// each one, reads it, and only then finds no handler for its channel and drops it. In a lockstep
// frame (~15 datagrams, 6 receiving processes) most deliveries are such drops: a controller sees
// every ATT_TRUTH and its own outputs looped back, a gyro every GYRO and ACTUATOR_CMD. A classic
// BPF program attached to the socket (SO_ATTACH_FILTER) keeps only:
//  - LCM short messages (magic "LC02") whose channel name is one of the subscribed names exactly
//    (LCM matches a subscription as the anchored regex ^pattern$; a literal name matches only
//    itself), and
//  - everything else unchanged: fragments ("LC03", whose later pieces carry no channel name),
//    datagrams too short or without LCM's magic (LCM counts and drops them itself, as before).
// Only literal names can be filtered: one pattern with a regex metacharacter and LcmNode attaches
// no filter. The kernel counts a filtered datagram as a receive drop of that socket
// (/proc/net/udp "drops", Udp InErrors), not as buffer overflow (RcvbufErrors).
#pragma once

#include <linux/filter.h>

#include <cstdint>
#include <string>
#include <vector>

namespace attsim {

// [B] What precedes the UDP payload in the packet a UDP socket's filter sees: the UDP header.
inline constexpr std::uint32_t kUdpFilterPayloadOffset = 8;

// True when an LCM subscription pattern can only match the channel of the same name: letters,
// digits, '_', '-', '/' (no regex metacharacter), 1 to 63 characters (LCM's channel limit).
bool isLiteralChannel(const std::string& pattern);

// The classic BPF program described above, for literal channel names (isLiteralChannel). The
// packet's UDP payload starts at payload_offset in what the filter sees (kUdpFilterPayloadOffset
// for a UDP socket, 0 for an AF_UNIX datagram socket). Throws std::invalid_argument for a name
// that is not literal or for an empty list (a filter that keeps no LCM message is never wanted).
std::vector<sock_filter> channelFilterProgram(const std::vector<std::string>& channels,
                                              std::uint32_t payload_offset);

// Attaches program to fd (SO_ATTACH_FILTER, replacing any filter there). False with *error.
bool attachSocketFilter(int fd, const std::vector<sock_filter>& program, std::string* error);
// Removes fd's filter (SO_DETACH_FILTER); true also when there was none.
bool detachSocketFilter(int fd);

// This process's open UDP/IPv4 sockets bound to port (host byte order), ascending fd numbers,
// from /proc/self/fd. Empty when there are none or /proc cannot be read.
std::vector<int> udpSocketsBoundTo(std::uint16_t port);

// The port of a udpm:// URL (7667 for "udpm://", LCM's default group); 0 for another provider, an
// address without a port, or an unreadable port (no filter is attached then).
std::uint16_t udpmPort(const std::string& url);

}  // namespace attsim
