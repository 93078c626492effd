#include "common/image_header.h"

#include <cstring>
#include <string>

namespace lamem {
namespace {

uint32_t Be32(const uint8_t* p) { return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3]; }
uint32_t Be16(const uint8_t* p) { return uint32_t{p[0]} << 8 | p[1]; }

Status Bad(const std::string& why) { return {ErrorCode::kInvalidArgument, "image: " + why}; }

Status Png(const uint8_t* d, size_t n, uint32_t* w, uint32_t* h) {
  static const uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (n < 8 || std::memcmp(d, kSig, 8) != 0) return Bad("PNG payload does not start with the PNG signature");
  if (n < 24 || std::memcmp(d + 12, "IHDR", 4) != 0) return Bad("PNG payload has no IHDR chunk after its signature");
  *w = Be32(d + 16);
  *h = Be32(d + 20);
  return Status::Ok();
}

Status Jpeg(const uint8_t* d, size_t n, uint32_t* w, uint32_t* h) {
  if (n < 4 || d[0] != 0xFF || d[1] != 0xD8) return Bad("JPEG payload does not start with SOI (FF D8)");
  size_t i = 2;
  while (i + 1 < n) {
    if (d[i] != 0xFF) return Bad("JPEG marker expected at byte " + std::to_string(i));
    while (i < n && d[i] == 0xFF) ++i;  // fill bytes
    if (i >= n) break;
    const uint8_t m = d[i++];
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // TEM, RSTn: no length
    if (m == 0xD9 || m == 0xDA) return Bad("JPEG payload has no frame header before its scan data");
    if (i + 2 > n) break;
    const uint32_t len = Be16(d + i);
    if (len < 2) return Bad("JPEG segment length " + std::to_string(len) + " at byte " + std::to_string(i));
    const bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      if (len < 7 || i + 7 > n) break;
      *h = Be16(d + i + 3);
      *w = Be16(d + i + 5);
      if (*h == 0) return Bad("JPEG frame height 0 (defined later by DNL) is not supported");
      return Status::Ok();
    }
    i += len;
  }
  return Bad("JPEG header truncated before its frame header");
}

}  // namespace

Status ReadImageHeader(ImageContainer kind, const uint8_t* data, size_t n, uint32_t* width, uint32_t* height) {
  return kind == ImageContainer::kPng ? Png(data, n, width, height) : Jpeg(data, n, width, height);
}

}  // namespace lamem
