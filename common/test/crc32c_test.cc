// CRC32C against the test vectors of RFC 3720 (iSCSI), appendix B.4, and the
// usual check value of "123456789".
#include "common/crc32c.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace lamem {
namespace {

TEST(Crc32c, Rfc3720Vectors) {
  std::vector<uint8_t> b(32, 0);
  EXPECT_EQ(Crc32c(b.data(), b.size()), 0x8A9136AAu);  // 32 bytes of zeros
  std::fill(b.begin(), b.end(), 0xFF);
  EXPECT_EQ(Crc32c(b.data(), b.size()), 0x62A8AB43u);  // 32 bytes of ones
  for (int i = 0; i < 32; ++i) b[i] = static_cast<uint8_t>(i);
  EXPECT_EQ(Crc32c(b.data(), b.size()), 0x46DD794Eu);  // 32 incrementing bytes
  for (int i = 0; i < 32; ++i) b[i] = static_cast<uint8_t>(31 - i);
  EXPECT_EQ(Crc32c(b.data(), b.size()), 0x113FDB5Cu);  // 32 decrementing bytes
  // An iSCSI SCSI Read (10) command PDU.
  const uint8_t pdu[48] = {0x01, 0xc0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
                           0x14, 0, 0, 0, 0, 0, 0x04, 0, 0, 0, 0, 0x14, 0, 0, 0, 0x18,
                           0x28, 0, 0, 0, 0, 0, 0, 0, 0x02, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(Crc32c(pdu, sizeof pdu), 0xD9963A56u);
  EXPECT_EQ(Crc32c(std::string("123456789")), 0xE3069283u);
  EXPECT_EQ(Crc32c(nullptr, 0), 0u);
}

TEST(Crc32c, ContinuesAcrossPiecesAndSeesEveryBitFlip) {
  const std::string s = "the quick brown fox jumps over the lazy dog";
  EXPECT_EQ(Crc32c(s.substr(10), Crc32c(s.substr(0, 10))), Crc32c(s));
  const uint32_t base = Crc32c(s);
  for (size_t i = 0; i < s.size(); ++i) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string t = s;
      t[i] = static_cast<char>(t[i] ^ (1 << bit));
      EXPECT_NE(Crc32c(t), base) << "byte " << i << " bit " << bit;
    }
  }
}

TEST(Crc32c, HardwareAndTableAgreeOnEveryLengthAndAlignment) {
  std::string s(300, '\0');
  for (size_t i = 0; i < s.size(); ++i) s[i] = static_cast<char>(i * 131 + 7);
  for (size_t off = 0; off < 9; ++off)
    for (size_t n = 0; off + n <= s.size(); n += 7)
      ASSERT_EQ(Crc32c(s.data() + off, n, 0x1234u), Crc32cPortable(s.data() + off, n, 0x1234u)) << off << " " << n;
  uint8_t zeros[32] = {};
  EXPECT_EQ(Crc32cPortable(zeros, 32), 0x8A9136AAu);
}

}  // namespace
}  // namespace lamem
