// FNV-1a, 64 bit: the one hash of the project (scenario and world hashes, the checksums of
// actor and checkpoint files, the keys of trained actors). Not cryptographic: it names and
// checks files, it does not defend them.
#pragma once
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace tdctm::util {

inline constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ULL;

// The hash of n bytes at p, continuing from h (kFnvOffset to start).
inline std::uint64_t fnv1a(const char* p, std::size_t n, std::uint64_t h = kFnvOffset) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}
inline std::uint64_t fnv1a(std::string_view s, std::uint64_t h = kFnvOffset) {
  return fnv1a(s.data(), s.size(), h);
}
// The hash as 16 lower-case hex digits.
inline std::string hex16(std::uint64_t h) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace tdctm::util
