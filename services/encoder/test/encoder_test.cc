// Parity of the encoder with training/lamem_ref: per-backbone ViT features,
// fused + projected X_t, tokenizer ids; and clear errors for bad images and
// bad instructions.
#include <gtest/gtest.h>

#include <cstdio>

#include "services/action_expert/test/fixture.h"
#include "services/encoder/encoder.h"
#include "services/encoder/image.h"

namespace lamem::encoder {
namespace {

constexpr float kTol = 1e-4f;

class EncoderParity : public ::testing::Test {
 protected:
  void SetUp() override {
    fx.Load();
    Status s = enc.Load(*fx.model, fx.cfg, testing::FixtureDir() + "/tokenizer.model");
    ASSERT_TRUE(s.ok()) << s.ToString();
    nn::Mat img = fx.Gold("image");
    image.resize(img.size());
    for (size_t i = 0; i < img.size(); ++i) image[i] = static_cast<uint8_t>(img.data()[i]);
  }
  testing::EngineFixture fx;
  Encoder enc;
  std::vector<uint8_t> image;
};

TEST_F(EncoderParity, VisionAndProjector) {
  nn::Mat x_t;
  enc.EncodeResized(image.data(), &x_t);
  float e0 = nn::MaxAbsDiff(enc.backbone_features(0), fx.Gold("vision.0.features"));
  float e1 = nn::MaxAbsDiff(enc.backbone_features(1), fx.Gold("vision.1.features"));
  float ex = nn::MaxAbsDiff(x_t, fx.Gold("x_t"));
  EXPECT_LE(e0, kTol);
  EXPECT_LE(e1, kTol);
  EXPECT_LE(ex, kTol);
  std::printf("parity vision.0=%.3g vision.1=%.3g x_t=%.3g\n", e0, e1, ex);
  // An image already at the model size goes through EncodeImage unchanged.
  nn::Mat x2;
  ASSERT_TRUE(enc.EncodeImage(image.data(), image.size(), fx.cfg.image_size, fx.cfg.image_size, &x2).ok());
  EXPECT_EQ(nn::MaxAbsDiff(x_t, x2), 0.f);
}

TEST_F(EncoderParity, TokenizerIds) {
  for (const auto& item : fx.meta["instructions"]) {
    std::vector<int> ids;
    nn::Mat prompt;
    Status s = enc.EncodeInstruction(item["text"].get<std::string>(), &ids, &prompt);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(ids, item["ids"].get<std::vector<int>>()) << item["text"];
    EXPECT_EQ(ids[0], 1);  // BOS first
    EXPECT_EQ(prompt.rows(), static_cast<int>(ids.size()));
  }
}

TEST_F(EncoderParity, BadInstructionsAreErrors) {
  std::vector<int> ids;
  nn::Mat p;
  EXPECT_EQ(enc.EncodeInstruction("", &ids, &p).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(enc.EncodeInstruction(std::string("pick\xff\xfe up"), &ids, &p).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(enc.EncodeInstruction(std::string("\xc0\xaf"), &ids, &p).code(), ErrorCode::kInvalidArgument);  // overlong
  EXPECT_EQ(enc.EncodeInstruction(std::string("a\x01" "b"), &ids, &p).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(enc.EncodeInstruction("pick up\nthe block", &ids, &p).code(), ErrorCode::kInvalidArgument);
  std::string longer;
  for (int i = 0; i < 20; ++i) longer += "pick up the red block ";
  EXPECT_EQ(enc.EncodeInstruction(longer, &ids, &p).code(), ErrorCode::kOutOfRange);
  EXPECT_EQ(enc.EncodeInstruction(std::string(5000, 'a'), &ids, &p).code(), ErrorCode::kOutOfRange);
  EXPECT_TRUE(IsValidUtf8("caf\xc3\xa9"));
  EXPECT_FALSE(IsValidUtf8("\xed\xa0\x80"));  // surrogate
}

TEST_F(EncoderParity, ImagesAreResizedOrRejected) {
  nn::Mat x;
  std::vector<uint8_t> big(120 * 90 * 3, 128);
  EXPECT_TRUE(enc.EncodeImage(big.data(), big.size(), 120, 90, &x).ok());
  EXPECT_EQ(x.rows(), fx.cfg.NumPatches());
  EXPECT_EQ(enc.EncodeImage(big.data(), big.size() - 1, 120, 90, &x).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(enc.EncodeImage(big.data(), 0, 0, 90, &x).code(), ErrorCode::kInvalidArgument);
  std::vector<uint8_t> out;
  EXPECT_EQ(ResizeImage(big.data(), big.size(), 120, 90, 28, &out).code(), ErrorCode::kOk);
  EXPECT_EQ(out.size(), 28u * 28 * 3);
  EXPECT_EQ(out[0], 128);
}

TEST(EncoderLoad, MissingTokenizerIsAnError) {
  testing::EngineFixture fx;
  fx.Load();
  Encoder e;
  Status s = e.Load(*fx.model, fx.cfg, "/nonexistent/tokenizer.model");
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
}

}  // namespace
}  // namespace lamem::encoder
