// Safetensors loader: round trips in each dtype, and every kind of damaged
// file gives a clear Status (never a crash).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "common/model/checkpoint.h"
#include "common/nn/safetensors.h"

namespace lamem::weights {
namespace {

std::string Tmp(const std::string& n) { return ::testing::TempDir() + "/" + n; }

std::string ReadAll(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}
void WriteAll(const std::string& p, const std::string& s) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(s.data(), s.size());
}
std::string RawFile(const std::string& header, size_t data_bytes) {
  std::string s(8, '\0');
  uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) s[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  return s + header + std::string(data_bytes, '\0');
}

TEST(SafeTensors, RoundTripAllDtypes) {
  std::vector<NamedTensor> ts = {{"a.weight", {2, 3}, {1, -2, 3.5f, 0.25f, -0.125f, 100}}, {"b", {3}, {1, 2, 3}}};
  for (StDType dt : {StDType::kF32, StDType::kF16, StDType::kBF16}) {
    std::string p = Tmp("rt.safetensors");
    ASSERT_TRUE(WriteSafeTensors(p, ts, dt, {{"format", "pt"}}).ok());
    std::unique_ptr<SafeTensors> st;
    Status s = SafeTensors::Open(p, &st);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(st->Names().size(), 2u);
    EXPECT_EQ(st->metadata().at("format"), "pt");
    nn::Mat m;
    ASSERT_TRUE(st->ReadMat("a.weight", {2, 3}, &m).ok());
    for (int i = 0; i < 6; ++i) EXPECT_EQ(m.data()[i], ts[0].values[i]);  // exactly representable
    EXPECT_EQ(m.rows(), 2);
    EXPECT_EQ(m.cols(), 3);
  }
}

TEST(SafeTensors, ErrorsNameTheProblem) {
  std::string p = Tmp("bad.safetensors");
  std::unique_ptr<SafeTensors> st;
  // Missing file.
  Status s = SafeTensors::Open(Tmp("does-not-exist"), &st);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  // Shorter than the length prefix.
  WriteAll(p, "abc");
  s = SafeTensors::Open(p, &st);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  // Header length beyond the file.
  WriteAll(p, RawFile("{}", 0).substr(0, 8));
  WriteAll(p, std::string("\xff\xff\x00\x00\x00\x00\x00\x00", 8) + "{}");
  s = SafeTensors::Open(p, &st);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  EXPECT_NE(s.message().find("header length"), std::string::npos);
  // Header not JSON.
  WriteAll(p, RawFile("{not json", 0));
  EXPECT_EQ(SafeTensors::Open(p, &st).code(), ErrorCode::kCorruptData);
  // Unknown dtype, bad offsets, size mismatch: each names the tensor.
  for (const std::string& h :
       {std::string(R"({"w":{"dtype":"I64","shape":[2],"data_offsets":[0,16]}})"),
        std::string(R"({"w":{"dtype":"F32","shape":[2],"data_offsets":[0,64]}})"),
        std::string(R"({"w":{"dtype":"F32","shape":[3],"data_offsets":[0,8]}})"),
        std::string(R"({"w":{"dtype":"F32","shape":[-1],"data_offsets":[0,8]}})"),
        std::string(R"({"w":{"dtype":"F32","shape":[2]}})")}) {
    WriteAll(p, RawFile(h, 8));
    s = SafeTensors::Open(p, &st);
    EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << h;
    EXPECT_NE(s.message().find("'w'"), std::string::npos) << s.message();
  }
  // Truncated data section.
  std::vector<NamedTensor> ts = {{"big", {64}, std::vector<float>(64, 1.f)}};
  ASSERT_TRUE(WriteSafeTensors(p, ts).ok());
  std::string full = ReadAll(p);
  WriteAll(p, full.substr(0, full.size() - 10));
  s = SafeTensors::Open(p, &st);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  EXPECT_NE(s.message().find("big"), std::string::npos);
  // Missing tensor, wrong shape, NaN value.
  ts = {{"w", {2, 2}, {1, 2, NAN, 4}}};
  ASSERT_TRUE(WriteSafeTensors(p, ts).ok());
  ASSERT_TRUE(SafeTensors::Open(p, &st).ok());
  std::vector<float> buf(4);
  s = st->ReadF32("missing.weight", {2, 2}, buf.data());
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find("missing.weight"), std::string::npos);
  s = st->ReadF32("w", {4}, buf.data());
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("[2,2]"), std::string::npos);
  s = st->ReadF32("w", {2, 2}, buf.data());
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  std::remove(p.c_str());
}

TEST(Checkpoint, OpensTheTinyCheckpointAndNamesMissingFiles) {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  const std::string dir = std::string(src ? src : ".") + "/checkpoints/tiny-untrained";
  Checkpoint c;
  Status s = OpenCheckpoint(dir, &c);
  ASSERT_TRUE(s.ok()) << s.ToString();
  EXPECT_TRUE(c.weights->Has("llm.embed_tokens.weight"));
  EXPECT_EQ(c.weights->Find("llm.embed_tokens.weight")->dtype, StDType::kF16);
  s = OpenCheckpoint(Tmp(""), &c);
  EXPECT_EQ(s.code(), ErrorCode::kNotFound);
  EXPECT_NE(s.message().find("config.json"), std::string::npos);
}

}  // namespace
}  // namespace lamem::weights
