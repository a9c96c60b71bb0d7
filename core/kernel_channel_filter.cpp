#include "core/kernel_channel_filter.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <lcm/lcm.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace attsim {
namespace {

constexpr std::uint32_t kLcmShortMagic = 0x4c433032;  // "LC02", big-endian as BPF loads words
constexpr std::uint32_t kLcmShortHeaderBytes = 8;     // magic + sequence number
constexpr std::uint32_t kAccept = 0xffffffffu;        // keep the whole datagram
constexpr std::uint32_t kDrop = 0;
constexpr std::uint16_t kLcmDefaultPort = 7667;

sock_filter statement(std::uint16_t code, std::uint32_t k) {
  return BPF_STMT(code, k);
}
sock_filter jump(std::uint16_t code, std::uint32_t k, std::uint8_t jt, std::uint8_t jf) {
  return BPF_JUMP(code, k, jt, jf);
}

bool channelChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-' || c == '/';
}

// One name's test: the datagram is long enough to hold "name\0" after the header, and those bytes
// are the name and its terminator. Every failed comparison jumps past the block's final accept.
void appendNameBlock(const std::string& name, std::uint32_t channel_offset,
                     std::vector<sock_filter>* program) {
  std::vector<sock_filter> block;
  std::vector<std::size_t> exits;  // jumps whose false branch leaves the block
  const std::string bytes = name + '\0';
  block.push_back(statement(BPF_MISC | BPF_TXA, 0));  // A = datagram length (kept in X)
  exits.push_back(block.size());
  block.push_back(jump(BPF_JMP | BPF_JGE | BPF_K,
                       channel_offset + static_cast<std::uint32_t>(bytes.size()), 0, 0));
  std::size_t at = 0;
  while (at < bytes.size()) {
    const std::size_t left = bytes.size() - at;
    const std::size_t width = left >= 4 ? 4 : (left >= 2 ? 2 : 1);
    const std::uint16_t size = width == 4 ? BPF_W : (width == 2 ? BPF_H : BPF_B);
    std::uint32_t value = 0;
    for (std::size_t i = 0; i < width; ++i) {
      value = (value << 8) | static_cast<unsigned char>(bytes[at + i]);
    }
    block.push_back(
        statement(BPF_LD | size | BPF_ABS, channel_offset + static_cast<std::uint32_t>(at)));
    exits.push_back(block.size());
    block.push_back(jump(BPF_JMP | BPF_JEQ | BPF_K, value, 0, 0));
    at += width;
  }
  block.push_back(statement(BPF_RET | BPF_K, kAccept));
  for (std::size_t index : exits) {
    // From the jump's next instruction to the first one after the block.
    block[index].jf = static_cast<std::uint8_t>(block.size() - index - 1);
  }
  program->insert(program->end(), block.begin(), block.end());
}

}  // namespace

bool isLiteralChannel(const std::string& pattern) {
  return !pattern.empty() && pattern.size() <= LCM_MAX_CHANNEL_NAME_LENGTH &&
         std::all_of(pattern.begin(), pattern.end(), channelChar);
}

std::vector<sock_filter> channelFilterProgram(const std::vector<std::string>& channels,
                                              std::uint32_t payload_offset) {
  if (channels.empty()) throw std::invalid_argument("channel filter: no channel to keep");
  for (const std::string& name : channels) {
    if (!isLiteralChannel(name)) {
      throw std::invalid_argument("channel filter: '" + name + "' is not a literal channel name");
    }
  }
  const std::uint32_t channel_offset = payload_offset + kLcmShortHeaderBytes;
  std::vector<sock_filter> program = {
      statement(BPF_LD | BPF_W | BPF_LEN, 0),
      // Shorter than LCM's header: not ours to judge (LCM drops it), and no load may fail below.
      jump(BPF_JMP | BPF_JGE | BPF_K, channel_offset, 1, 0),
      statement(BPF_RET | BPF_K, kAccept),
      statement(BPF_MISC | BPF_TAX, 0),  // X = length, for every name's bound check
      statement(BPF_LD | BPF_W | BPF_ABS, payload_offset),
      // Not a short message (a fragment, or not LCM at all): kept.
      jump(BPF_JMP | BPF_JEQ | BPF_K, kLcmShortMagic, 1, 0),
      statement(BPF_RET | BPF_K, kAccept),
  };
  for (const std::string& name : channels) appendNameBlock(name, channel_offset, &program);
  program.push_back(statement(BPF_RET | BPF_K, kDrop));
  return program;
}

bool attachSocketFilter(int fd, const std::vector<sock_filter>& program, std::string* error) {
  sock_fprog fprog{};
  fprog.len = static_cast<unsigned short>(program.size());
  fprog.filter = const_cast<sock_filter*>(program.data());
  if (program.size() > BPF_MAXINSNS ||
      setsockopt(fd, SOL_SOCKET, SO_ATTACH_FILTER, &fprog, sizeof(fprog)) != 0) {
    if (error != nullptr) {
      *error = program.size() > BPF_MAXINSNS
                   ? "program too long"
                   : std::string("SO_ATTACH_FILTER: ") + std::strerror(errno);
    }
    return false;
  }
  return true;
}

bool detachSocketFilter(int fd) {
  int unused = 0;
  return setsockopt(fd, SOL_SOCKET, SO_DETACH_FILTER, &unused, sizeof(unused)) == 0 ||
         errno == ENOENT;
}

std::vector<int> udpSocketsBoundTo(std::uint16_t port) {
  std::vector<int> fds;
  DIR* dir = opendir("/proc/self/fd");
  if (dir == nullptr) return fds;
  const int own = dirfd(dir);
  while (const dirent* entry = readdir(dir)) {
    char* end = nullptr;
    const long fd = std::strtol(entry->d_name, &end, 10);
    if (end == entry->d_name || *end != '\0' || fd == own) continue;
    int type = 0;
    int domain = 0;
    int protocol = 0;
    socklen_t len = sizeof(int);
    if (getsockopt(static_cast<int>(fd), SOL_SOCKET, SO_TYPE, &type, &len) != 0 ||
        type != SOCK_DGRAM) {
      continue;
    }
    len = sizeof(int);
    if (getsockopt(static_cast<int>(fd), SOL_SOCKET, SO_DOMAIN, &domain, &len) != 0 ||
        domain != AF_INET) {
      continue;
    }
    len = sizeof(int);
    if (getsockopt(static_cast<int>(fd), SOL_SOCKET, SO_PROTOCOL, &protocol, &len) != 0 ||
        protocol != IPPROTO_UDP) {
      continue;
    }
    sockaddr_in address{};
    socklen_t address_len = sizeof(address);
    if (getsockname(static_cast<int>(fd), reinterpret_cast<sockaddr*>(&address), &address_len) !=
            0 ||
        address.sin_family != AF_INET || ntohs(address.sin_port) != port) {
      continue;
    }
    fds.push_back(static_cast<int>(fd));
  }
  closedir(dir);
  std::sort(fds.begin(), fds.end());
  return fds;
}

std::uint16_t udpmPort(const std::string& url) {
  const std::string scheme = "udpm://";
  if (url.compare(0, scheme.size(), scheme) != 0) return 0;
  std::string network = url.substr(scheme.size());
  network = network.substr(0, network.find('?'));
  if (network.empty()) return kLcmDefaultPort;  // LCM's default group and port
  const std::size_t colon = network.find(':');
  if (colon == std::string::npos) return 0;  // LCM 1.3.1 then leaves the port unset
  const std::string digits = network.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(digits.c_str(), &end, 0);  // as LCM reads it: 0x1df3 is 7667
  if (digits.empty() || *end != '\0' || port <= 0 || port > 65535) return 0;
  return static_cast<std::uint16_t>(port);
}

}  // namespace attsim
