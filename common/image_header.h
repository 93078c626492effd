// Image dimensions read from a PNG or JPEG header, before any decoding, so
// an image too large to decode (a small file can claim 8192 x 8192) is
// refused at the edge with the same limit as a raw image (validate.h).
// PNG: the IHDR chunk that must follow the signature. JPEG: the first
// start-of-frame segment (SOF0-SOF15 but DHT/JPG/DAC), walking the marker
// segments from SOI. Stateless and thread-safe.
#pragma once

#include <cstddef>
#include <cstdint>

#include "common/status.h"

namespace lamem {

enum class ImageContainer { kPng, kJpeg };

// kInvalidArgument naming the field `image` when the header is missing,
// truncated or malformed.
Status ReadImageHeader(ImageContainer kind, const uint8_t* data, size_t n, uint32_t* width, uint32_t* height);

}  // namespace lamem
