// HMAC-SHA256 (FIPS 180-4, RFC 2104) for authenticating inbound commands on a shared
// network (daemon.yaml lcm.auth_key_file).  Small, allocation-free, no dependency; checked
// against the RFC 4231 test vectors and Python's hmac module (tests/cpp/test_hmac.cpp,
// tests/python/test_daemon_auth.py).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace coman::daemon {

using Sha256Digest = std::array<std::uint8_t, 32>;

class Sha256 {
 public:
  Sha256() { reset(); }
  void reset();
  void update(const void* data, std::size_t n);
  Sha256Digest finish();

 private:
  void block(const std::uint8_t* p);
  std::array<std::uint32_t, 8> h_{};
  std::array<std::uint8_t, 64> buf_{};
  std::size_t used_ = 0;
  std::uint64_t bits_ = 0;
};

// HMAC-SHA256 of (a, b) concatenated, keyed by `key`.
Sha256Digest hmac_sha256(const std::uint8_t* key, std::size_t key_len, const void* a, std::size_t a_len,
                         const void* b = nullptr, std::size_t b_len = 0);

// Constant-time comparison of two digests (no early exit on the first differing byte).
bool digest_equal(const std::uint8_t* x, const std::uint8_t* y, std::size_t n);

}  // namespace coman::daemon
