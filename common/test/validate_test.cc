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
  o.image = {1, 2, 3};
  EXPECT_TRUE(ValidateObservation(o).ok());
  o.episode_id = 0;
  EXPECT_NE(ValidateObservation(o).message().find("episode_id"), std::string::npos);
  o.episode_id = 1;
  o.step = -1;
  EXPECT_NE(ValidateObservation(o).message().find("step"), std::string::npos);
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
