// Validation at the edge: each bad input is rejected with the documented code
// and a message naming the field.
#include "common/validate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace lamem {
namespace {

Tensor Filled(std::vector<uint32_t> shape, float v) {
  Tensor t = Tensor::Zeros(DType::kF32, std::move(shape));
  for (size_t i = 0; i < t.NumElements(); ++i) t.f32()[i] = v;
  return t;
}

TensorSpec Spec(std::vector<int64_t> dims) {
  TensorSpec s;
  s.dims = std::move(dims);
  return s;
}

TEST(ValidateTensor, AcceptsWellFormed) {
  EXPECT_TRUE(ValidateTensor(Filled({4, 8}, 1.f), Spec({4, 8}), "x").ok());
  EXPECT_TRUE(ValidateTensor(Filled({4, 8}, 1.f), Spec({TensorSpec::kAnyDim, 8}), "x").ok());
}

TEST(ValidateTensor, RejectsWrongRankAndDim) {
  Status s = ValidateTensor(Filled({4, 8}, 1.f), Spec({4, 8, 1}), "visual_tokens");
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("visual_tokens.shape"), std::string::npos) << s.message();
  s = ValidateTensor(Filled({4, 7}, 1.f), Spec({4, 8}), "visual_tokens");
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("visual_tokens.shape[1]: expected 8, got 7"), std::string::npos) << s.message();
}

TEST(ValidateTensor, RejectsTruncatedPayload) {
  Tensor t = Filled({4, 8}, 1.f);
  t.data.resize(t.data.size() - 3);
  Status s = ValidateTensor(t, Spec({4, 8}), "actions");
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("actions.data"), std::string::npos) << s.message();
}

TEST(ValidateTensor, RejectsUnknownDType) {
  Tensor t = Filled({2}, 1.f);
  t.dtype = static_cast<DType>(77);
  Status s = ValidateTensor(t, Spec({2}), "x");
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("unknown dtype code 77"), std::string::npos) << s.message();
}

TEST(ValidateTensor, RejectsNaNAndInfInEveryFloatType) {
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    Tensor t = Filled({3, 5}, 0.5f);
    t.f32()[7] = bad;
    for (DType d : {DType::kF32, DType::kF16, DType::kBF16}) {
      Tensor td = t.ToDType(d);
      Status s = ValidateTensor(td, Spec({3, 5}), "z");
      EXPECT_EQ(s.code(), ErrorCode::kNonFinite) << DTypeName(d);
      EXPECT_NE(s.message().find("flat index 7"), std::string::npos) << s.message();
    }
  }
}

TEST(ValidateTensor, RejectsOversized) {
  TensorSpec spec = Spec({TensorSpec::kAnyDim, 4});
  spec.max_dim = 100;
  Status s = ValidateTensor(Filled({101, 4}, 0.f), spec, "x");
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
  spec.max_dim = 1u << 20;
  spec.max_bytes = 1000;
  s = ValidateTensor(Filled({100, 4}, 0.f), spec, "x");
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
}

TEST(ValidateTensor, HostileShapeDoesNotOverflow) {
  Tensor t;
  t.shape = {0xffffffffu, 0xffffffffu, 0xffffffffu};
  t.data.resize(16);
  TensorSpec spec = Spec({TensorSpec::kAnyDim, TensorSpec::kAnyDim, TensorSpec::kAnyDim});
  spec.max_dim = 0xffffffffu;
  EXPECT_FALSE(ValidateTensor(t, spec, "x").ok());
}

TEST(ValidateText, Utf8) {
  EXPECT_TRUE(ValidateText("pick up the red block", 100, "i").ok());
  EXPECT_TRUE(ValidateText("put the caf\xc3\xa9 cup \xe2\x86\x92 left", 100, "i").ok());
  EXPECT_EQ(ValidateText("bad \xff byte", 100, "i").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ValidateText("overlong \xc0\xaf", 100, "i").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ValidateText("surrogate \xed\xa0\x80", 100, "i").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ValidateText("truncated \xe2\x86", 100, "i").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ValidateText(std::string("nul\0x", 5), 100, "i").code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(ValidateText(std::string(101, 'a'), 100, "i").code(), ErrorCode::kOutOfRange);
}

TEST(ValidateObservation, RawAndEncodedImages) {
  msg::Observation o;
  o.episode_id = 3;
  o.step = 0;
  o.instruction = "stack the blocks";
  o.width = 4;
  o.height = 2;
  o.image.assign(4 * 2 * 3, 7);
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.image.pop_back();
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kInvalidArgument);
  o.image_format = 9;
  EXPECT_NE(ValidateObservation(o).message().find("image_format"), std::string::npos);
  o.image_format = static_cast<uint8_t>(msg::ImageFormat::kPng);
  o.image.clear();
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kInvalidArgument);
  o.image = {1, 2, 3};  // no PNG header
  EXPECT_NE(ValidateObservation(o).message().find("PNG signature"), std::string::npos);
  o.image = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R', 0, 0, 0, 8, 0, 0, 0, 4, 8, 2};
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.episode_id = 0;
  EXPECT_NE(ValidateObservation(o).message().find("episode_id"), std::string::npos);
  o.episode_id = 1;
  o.step = -1;
  EXPECT_NE(ValidateObservation(o).message().find("step"), std::string::npos);
}

// Encoded images: dims from the header, one limit for every format.
TEST(ValidateObservation, EncodedImageDimsComeFromTheHeader) {
  msg::Observation o;
  o.episode_id = 3;
  o.instruction = "stack the blocks";
  o.image_format = static_cast<uint8_t>(msg::ImageFormat::kPng);
  auto png = [](uint32_t w, uint32_t h) {
    std::vector<uint8_t> b = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R'};
    for (uint32_t v : {w, h})
      for (int k = 3; k >= 0; --k) b.push_back(static_cast<uint8_t>(v >> (8 * k)));
    b.insert(b.end(), {8, 2, 0, 0, 0});
    return b;
  };
  o.image = png(4096, 4096);
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.image = png(8192, 8192);
  Status s = ValidateObservation(o);
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
  EXPECT_NE(s.message().find("8192x8192 outside 1..4096x4096"), std::string::npos) << s.message();
  o.image = png(0, 5);
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kOutOfRange);
  o.image = png(8, 8);
  o.image.resize(20);  // truncated inside IHDR
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kInvalidArgument);
  // Raw images share the limit.
  o.image_format = static_cast<uint8_t>(msg::ImageFormat::kRawRgb8);
  o.width = 4097;
  o.height = 1;
  o.image.assign(4097 * 3, 0);
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kOutOfRange);

  // JPEG: SOI, an APP0 segment, then SOF0 (precision, height, width).
  o.image_format = static_cast<uint8_t>(msg::ImageFormat::kJpeg);
  auto jpeg = [](uint16_t w, uint16_t h, uint8_t sof) {
    std::vector<uint8_t> b = {0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, 'J', 'F', 'I', 'F', 0, 1, 1, 0, 0, 1, 0, 1, 0, 0};
    b.insert(b.end(), {0xFF, 0xFF, sof, 0x00, 0x11, 0x08, static_cast<uint8_t>(h >> 8), static_cast<uint8_t>(h),
                       static_cast<uint8_t>(w >> 8), static_cast<uint8_t>(w), 3, 1, 0x22, 0, 2, 0x11, 1, 3, 0x11, 1});
    return b;
  };
  o.image = jpeg(640, 480, 0xC0);
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.image = jpeg(640, 480, 0xC2);  // progressive
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.image = jpeg(60000, 480, 0xC0);
  s = ValidateObservation(o);
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
  EXPECT_NE(s.message().find("JPEG header's width/height: 60000x480"), std::string::npos) << s.message();
  o.image = jpeg(640, 480, 0xDA);  // scan data before any frame header
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kInvalidArgument);
  o.image = {0xFF, 0xD8, 0xFF, 0xE0, 0x00};
  EXPECT_EQ(ValidateObservation(o).code(), ErrorCode::kInvalidArgument);
  o.image = {0x00, 0xD8, 0xFF};
  EXPECT_NE(ValidateObservation(o).message().find("SOI"), std::string::npos);
}

TEST(ValidateEpisodeControl, StringsAreCheckedLikeInstructions) {
  msg::EpisodeControl c;
  c.episode_id = 4;
  c.instruction = "stack the blocks";
  c.task = "stack";
  EXPECT_TRUE(ValidateEpisodeControl(c).ok());
  c.instruction.clear();  // an end carries none
  EXPECT_TRUE(ValidateEpisodeControl(c).ok());
  c.instruction = "bad \xff";
  Status s = ValidateEpisodeControl(c);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("episode_control.instruction: invalid UTF-8"), std::string::npos) << s.message();
  c.instruction = "ok";
  c.task = "red\x1b[0m";
  EXPECT_NE(ValidateEpisodeControl(c).message().find("episode_control.task: control byte"), std::string::npos);
  c.task = std::string(1025, 'a');
  EXPECT_EQ(ValidateEpisodeControl(c).code(), ErrorCode::kOutOfRange);
  c.task.clear();
  c.command = 9;
  EXPECT_NE(ValidateEpisodeControl(c).message().find("command"), std::string::npos);
  c.command = 0;
  c.episode_id = 0;
  EXPECT_NE(ValidateEpisodeControl(c).message().find("episode_id"), std::string::npos);
}

TEST(ValidateObservation, State) {
  msg::Observation o;
  o.episode_id = 3;
  o.instruction = "stack the blocks";
  o.width = 2;
  o.height = 2;
  o.image.assign(2 * 2 * 3, 7);
  EXPECT_TRUE(ValidateObservation(o).ok());  // no state: fine (a checkpoint may read none)
  o.state = {0.1f, -0.2f, 0.3f, 0.056f};
  EXPECT_TRUE(ValidateObservation(o).ok());
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    o.state[2] = bad;
    const Status s = ValidateObservation(o);
    EXPECT_EQ(s.code(), ErrorCode::kNonFinite) << bad;
    EXPECT_NE(s.message().find("observation.state[2]"), std::string::npos) << s.message();
  }
  o.state.assign(64, 0.5f);
  EXPECT_TRUE(ValidateObservation(o).ok());  // the bound itself
  o.state.push_back(0.5f);
  const Status s = ValidateObservation(o);
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
  EXPECT_NE(s.message().find("observation.state"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("65"), std::string::npos) << s.message();
}

TEST(Tensor, HalfAndBFloat16RoundTrip) {
  // Exactly representable values survive both formats; others round to nearest.
  for (float v : {0.f, -0.f, 1.f, -2.5f, 65504.f, 6.1035156e-05f, 5.9604645e-08f}) {
    EXPECT_EQ(HalfToFloat(FloatToHalf(v)), v) << v;
  }
  EXPECT_EQ(HalfToFloat(FloatToHalf(1.0f + 1.0f / 4096)), 1.0f);  // ties to even
  EXPECT_TRUE(std::isinf(HalfToFloat(FloatToHalf(70000.f))));
  EXPECT_TRUE(std::isnan(HalfToFloat(FloatToHalf(std::nanf("")))));
  for (float v : {0.f, 1.f, -3.f, 1.5e30f}) {
    float r = BFloat16ToFloat(FloatToBFloat16(v));
    EXPECT_NEAR(r, v, std::fabs(v) / 128) << v;
  }
  EXPECT_EQ(BFloat16ToFloat(FloatToBFloat16(1.0f + 1.0f / 256)), 1.0f);  // ties to even
  EXPECT_TRUE(std::isnan(BFloat16ToFloat(FloatToBFloat16(std::nanf("")))));
}

TEST(Tensor, SizeConsistency) {
  Tensor t = Tensor::Zeros(DType::kBF16, {3, 4});
  EXPECT_EQ(t.data.size(), 24u);
  EXPECT_TRUE(t.ConsistentSize());
  Tensor scalar = Tensor::Zeros(DType::kF32, {});
  EXPECT_EQ(scalar.NumElements(), 1u);
  Tensor empty = Tensor::Zeros(DType::kF32, {0, 16});
  EXPECT_EQ(empty.data.size(), 0u);
  EXPECT_TRUE(empty.ConsistentSize());
}

}  // namespace
}  // namespace lamem
