// SHA-256 and HMAC-SHA256 against the published test vectors (FIPS 180-2 examples,
// RFC 4231 test cases 1, 2 and 6).
#include <gtest/gtest.h>

#include <string>

#include "hmac_sha256.hpp"

using namespace coman::daemon;

namespace {
std::string hex(const Sha256Digest& d) {
  static const char* x = "0123456789abcdef";
  std::string s;
  for (std::uint8_t b : d) {
    s += x[b >> 4];
    s += x[b & 15];
  }
  return s;
}
Sha256Digest sha(const std::string& m) {
  Sha256 s;
  s.update(m.data(), m.size());
  return s.finish();
}
Sha256Digest mac(const std::string& key, const std::string& m) {
  return hmac_sha256(reinterpret_cast<const std::uint8_t*>(key.data()), key.size(), m.data(), m.size());
}
}  // namespace

TEST(Sha256, FipsExamples) {
  EXPECT_EQ(hex(sha("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hex(sha("")), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hex(sha("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // One million 'a', fed in uneven pieces (the block boundary handling).
  Sha256 s;
  const std::string chunk(997, 'a');
  std::size_t n = 0;
  while (n + chunk.size() <= 1000000) {
    s.update(chunk.data(), chunk.size());
    n += chunk.size();
  }
  s.update(chunk.data(), 1000000 - n);
  EXPECT_EQ(hex(s.finish()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(HmacSha256, Rfc4231) {
  EXPECT_EQ(hex(mac(std::string(20, '\x0b'), "Hi There")),
            "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
  EXPECT_EQ(hex(mac("Jefe", "what do ya want for nothing?")),
            "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
  EXPECT_EQ(hex(mac(std::string(131, '\xaa'), "Test Using Larger Than Block-Size Key - Hash Key First")),
            "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
  // Two pieces give the MAC of their concatenation.
  const std::string k = "key";
  const auto two = hmac_sha256(reinterpret_cast<const std::uint8_t*>(k.data()), k.size(), "Hi ", 3, "There", 5);
  EXPECT_EQ(two, mac(k, "Hi There"));
  EXPECT_TRUE(digest_equal(two.data(), mac(k, "Hi There").data(), 32));
  EXPECT_FALSE(digest_equal(two.data(), mac(k, "Hi there").data(), 32));
}
