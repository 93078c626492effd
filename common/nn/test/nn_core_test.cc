// Unit tests of the numeric core against naive reference loops.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "common/nn/activations.h"
#include "common/nn/attention.h"
#include "common/nn/fast_math.h"
#include "common/nn/linear.h"
#include "common/nn/norm.h"
#include "common/nn/transformer_block.h"
#include "common/nn/safetensors.h"

namespace lamem::nn {
namespace {

Mat Random(int r, int c, uint32_t seed, float scale = 1.f) {
  std::mt19937 g(seed);
  std::normal_distribution<float> d(0.f, scale);
  Mat m(r, c);
  for (size_t i = 0; i < m.size(); ++i) m.data()[i] = d(g);
  return m;
}

std::vector<float> ToVec(const Mat& m) { return std::vector<float>(m.data(), m.data() + m.size()); }

TEST(Mat, ResizeKeepsCapacity) {
  Mat m(8, 8);
  const float* p = m.data();
  m.Resize(4, 4);
  EXPECT_EQ(m.data(), p);
  m.Resize(8, 8);
  EXPECT_EQ(m.data(), p);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % 64, 0u);
}

TEST(Linear, MatchesNaive) {
  for (int M : {1, 7, 33}) {
    Linear lin;
    Mat w = Random(19, 23, 1), b = Random(1, 19, 2);
    lin.Set(w, b);
    Mat x = Random(M, 23, 3), y;
    lin.Forward(x, &y);
    ASSERT_EQ(y.rows(), M);
    for (int i = 0; i < M; ++i)
      for (int o = 0; o < 19; ++o) {
        double s = b.data()[o];
        for (int k = 0; k < 23; ++k) s += x.at(i, k) * w.at(o, k);
        EXPECT_NEAR(y.at(i, o), s, 1e-4);
      }
    // Second call reuses the cached primitive and gives the same answer.
    Mat y2;
    lin.Forward(x, &y2);
    EXPECT_EQ(MaxAbsDiff(y, y2), 0.f);
  }
}

TEST(Linear, Bf16WeightsStayClose) {
  Mat w = Random(64, 96, 21, 0.1f), b = Random(1, 64, 22), x = Random(40, 96, 23), y32, y16;
  Linear l32, l16;
  l32.Set(w, b);
  l16.Set(w, b, GemmPrecision::kBF16);
  l32.Forward(x, &y32);
  l16.Forward(x, &y16);
  // bf16 keeps 8 mantissa bits: |err| ~ 2^-8 * sqrt(K) * |w||x|.
  EXPECT_LT(MaxAbsDiff(y32, y16), 0.05f);
  if (Bf16GemmSupported()) {
    EXPECT_EQ(l16.precision(), GemmPrecision::kBF16);
    EXPECT_GT(MaxAbsDiff(y32, y16), 0.f);
  } else {  // an AVX2-only CPU or the Eigen backend: fp32, bit for bit
    EXPECT_EQ(l16.precision(), GemmPrecision::kF32);
    EXPECT_EQ(MaxAbsDiff(y32, y16), 0.f);
  }
}

TEST(Norms, LayerNormAndRms) {
  Mat x = Random(5, 32, 4, 3.f);
  Mat w = Random(1, 32, 5), b = Random(1, 32, 6);
  LayerNorm ln;
  ln.Set(32, w, b, true, 1e-5f);
  LayerNorm ln_plain;
  ln_plain.Set(32, Mat(), Mat(), false, 1e-6f);
  RMSNorm rms;
  rms.Set(32, w, 1e-6f);
  Mat y, yp, yr;
  ln.Forward(x, &y);
  ln_plain.Forward(x, &yp);
  rms.Forward(x, &yr);
  for (int r = 0; r < 5; ++r) {
    double mean = 0, var = 0, ss = 0;
    for (int i = 0; i < 32; ++i) mean += x.at(r, i), ss += x.at(r, i) * x.at(r, i);
    mean /= 32;
    for (int i = 0; i < 32; ++i) var += (x.at(r, i) - mean) * (x.at(r, i) - mean);
    var /= 32;
    for (int i = 0; i < 32; ++i) {
      double n = (x.at(r, i) - mean) / std::sqrt(var + 1e-5);
      EXPECT_NEAR(y.at(r, i), n * w.data()[i] + b.data()[i], 1e-5);
      EXPECT_NEAR(yp.at(r, i), (x.at(r, i) - mean) / std::sqrt(var + 1e-6), 1e-5);
      EXPECT_NEAR(yr.at(r, i), x.at(r, i) / std::sqrt(ss / 32 + 1e-6) * w.data()[i], 1e-5);
    }
  }
  Mat inplace = x;
  ln.Forward(inplace, &inplace);
  EXPECT_LT(MaxAbsDiff(inplace, y), 1e-7);
}

TEST(Activations, KnownValues) {
  float v[3] = {1.f, -1.f, 0.f};
  GeluErf(v, 3);
  EXPECT_NEAR(v[0], 0.8413447f, 1e-6);
  EXPECT_NEAR(v[1], -0.1586553f, 1e-6);
  float t[1] = {1.f};
  GeluTanh(t, 1);
  EXPECT_NEAR(t[0], 0.8411920f, 1e-6);
  float s[1] = {1.f};
  Silu(s, 1);
  EXPECT_NEAR(s[0], 0.7310586f, 1e-6);
  float ninf = -INFINITY;
  float row[3] = {ninf, ninf, ninf};
  SoftmaxRow(row, 3);
  EXPECT_EQ(row[0], 0.f);
  float row2[3] = {1.f, 2.f, ninf};
  SoftmaxRow(row2, 3);
  EXPECT_NEAR(row2[0] + row2[1], 1.f, 1e-6);
  EXPECT_EQ(row2[2], 0.f);
}

// Naive attention for one query row of one head.
void NaiveAttend(const Mat& q, const Mat& k, const Mat& v, int heads, const std::vector<uint8_t>& allowed,
                 Mat* out) {
  const int Tq = q.rows(), Tk = k.rows(), D = q.cols(), dh = D / heads;
  out->Resize(Tq, D);
  out->SetZero();
  for (int h = 0; h < heads; ++h)
    for (int i = 0; i < Tq; ++i) {
      std::vector<double> s(Tk);
      double mx = -1e300;
      bool any = false;
      for (int j = 0; j < Tk; ++j) {
        if (!allowed[i * Tk + j]) continue;
        double d = 0;
        for (int c = 0; c < dh; ++c) d += q.at(i, h * dh + c) * k.at(j, h * dh + c);
        s[j] = d / std::sqrt(double(dh));
        mx = std::max(mx, s[j]);
        any = true;
      }
      if (!any) continue;
      double z = 0;
      for (int j = 0; j < Tk; ++j) z += allowed[i * Tk + j] ? std::exp(s[j] - mx) : 0;
      for (int j = 0; j < Tk; ++j) {
        if (!allowed[i * Tk + j]) continue;
        double p = std::exp(s[j] - mx) / z;
        for (int c = 0; c < dh; ++c) out->at(i, h * dh + c) += p * v.at(j, h * dh + c);
      }
    }
}

TEST(Attention, MasksMatchNaive) {
  const int T = 9, D = 32, H = 4;
  Mat q = Random(T, D, 7), k = Random(T, D, 8), v = Random(T, D, 9);
  AttnScratch scratch;
  Mat out(T, D), ref;
  // No mask.
  std::vector<uint8_t> all(T * T, 1), causal(T * T, 0), dense(T * T, 0);
  for (int i = 0; i < T; ++i)
    for (int j = 0; j <= i; ++j) causal[i * T + j] = 1;
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < T; ++j) dense[i * T + j] = (i >= 6) || (j < 6);  // slots read all, others not slots
  dense[3 * T + 0] = dense[3 * T + 1] = dense[3 * T + 2] = dense[3 * T + 3] = dense[3 * T + 4] = dense[3 * T + 5] = 0;
  struct Case { AttnMask m; const std::vector<uint8_t>* a; };
  for (const Case& c : {Case{AttnMask::None(), &all}, Case{AttnMask::Causal(), &causal},
                        Case{AttnMask::Dense(dense.data()), &dense}}) {
    Attend(q.data(), D, k.data(), D, v.data(), D, T, T, H, D / H, c.m, out.data(), D, &scratch);
    NaiveAttend(q, k, v, H, *c.a, &ref);
    EXPECT_LT(MaxAbsDiff(out, ref), 1e-5);
  }
  // Row 3 of `dense` may attend nothing: zeros, not NaN.
  for (int c = 0; c < D; ++c) EXPECT_EQ(out.at(3, c), 0.f);
}

TEST(Attention, CausalBlocksAndOffsetMatchNaive) {
  // Several 32-row blocks, and queries that start at key position 30.
  const int Tk = 70, D = 32, H = 2;
  for (int off : {0, 30}) {
    const int Tq = Tk - off;
    Mat q = Random(Tq, D, 11), k = Random(Tk, D, 12), v = Random(Tk, D, 13), out(Tq, D), ref;
    std::vector<uint8_t> allowed(Tq * Tk, 0);
    for (int i = 0; i < Tq; ++i)
      for (int j = 0; j <= off + i; ++j) allowed[i * Tk + j] = 1;
    AttnScratch scratch;
    Attend(q.data(), D, k.data(), D, v.data(), D, Tq, Tk, H, D / H, AttnMask::Causal(off), out.data(), D, &scratch);
    NaiveAttend(q, k, v, H, allowed, &ref);
    EXPECT_LT(MaxAbsDiff(out, ref), 1e-5) << off;
  }
}

TEST(FastExp, CloseToStdExp) {
  float worst = 0.f;
  for (float x = -87.f; x < 88.f; x += 0.01f) {
    const float r = FastExp(x) / std::exp(x) - 1.f;
    worst = std::max(worst, std::fabs(r));
  }
  EXPECT_LT(worst, 5e-7f);
  EXPECT_EQ(FastExp(-INFINITY), 0.f);
  EXPECT_EQ(FastExp(-100.f), 0.f);
  EXPECT_TRUE(std::isinf(FastExp(100.f)));
  EXPECT_EQ(FastExp(0.f), 1.f);
}

TEST(FastErf, CloseToStdErf) {
  float worst = 0.f;
  for (float x = -6.f; x < 6.f; x += 0.001f) worst = std::max(worst, std::fabs(FastErf(x) - std::erf(x)));
  EXPECT_LT(worst, 5e-7f);  // 1.5e-7 of the formula plus float rounding
}

TEST(Rope, RotatesPairsAndKeepsNorm) {
  Rope r;
  r.Init(8, 10000.f, 16);
  Mat x = Random(3, 16, 10);
  Mat y = x;
  r.Apply(y.data(), 3, 16, 2, 5);
  for (int t = 0; t < 3; ++t)
    for (int h = 0; h < 2; ++h)
      for (int i = 0; i < 4; ++i) {
        double a = (t + 5) * std::pow(10000.0, -2.0 * i / 8);
        float x1 = x.at(t, h * 8 + i), x2 = x.at(t, h * 8 + i + 4);
        EXPECT_NEAR(y.at(t, h * 8 + i), x1 * std::cos(a) - x2 * std::sin(a), 1e-4);
        EXPECT_NEAR(y.at(t, h * 8 + i + 4), x2 * std::cos(a) + x1 * std::sin(a), 1e-4);
      }
}

TEST(TransformerBlock, LoadsAndMatchesComposition) {
  const int D = 16, H = 2, M = 32, T = 5;
  std::vector<weights::NamedTensor> ts;
  auto add = [&](const std::string& n, std::vector<int64_t> shape, uint32_t seed) {
    Mat m = Random(shape[0], shape.size() > 1 ? shape[1] : 1, seed, 0.3f);
    ts.push_back({n, shape, ToVec(m)});
  };
  add("b.norm1.weight", {D}, 1);
  add("b.norm1.bias", {D}, 2);
  add("b.attn.qkv.weight", {3 * D, D}, 3);
  add("b.attn.qkv.bias", {3 * D}, 4);
  add("b.attn.proj.weight", {D, D}, 5);
  add("b.attn.proj.bias", {D}, 6);
  add("b.norm2.weight", {D}, 7);
  add("b.norm2.bias", {D}, 8);
  add("b.mlp.fc1.weight", {M, D}, 9);
  add("b.mlp.fc1.bias", {M}, 10);
  add("b.mlp.fc2.weight", {D, M}, 11);
  add("b.mlp.fc2.bias", {D}, 12);
  add("b.ls1.gamma", {D}, 13);
  add("b.ls2.gamma", {D}, 14);
  std::string path = ::testing::TempDir() + "/block.safetensors";
  ASSERT_TRUE(weights::WriteSafeTensors(path, ts).ok());
  std::unique_ptr<weights::SafeTensors> st;
  ASSERT_TRUE(weights::SafeTensors::Open(path, &st).ok());
  BlockOptions o;
  o.dim = D;
  o.heads = H;
  o.mlp_hidden = M;
  o.layerscale = true;
  TransformerBlock blk;
  Status s = blk.Load(*st, "b", o);
  ASSERT_TRUE(s.ok()) << s.ToString();
  // Composition from the parts.
  LayerNorm n1, n2;
  ASSERT_TRUE(n1.Load(*st, "b.norm1", D, true, 1e-6f).ok());
  ASSERT_TRUE(n2.Load(*st, "b.norm2", D, true, 1e-6f).ok());
  SelfAttention at;
  ASSERT_TRUE(at.Load(*st, "b.attn", D, H, true).ok());
  Linear f1, f2;
  ASSERT_TRUE(f1.Load(*st, "b.mlp.fc1", D, M, true).ok());
  ASSERT_TRUE(f2.Load(*st, "b.mlp.fc2", M, D, true).ok());
  Mat ls1, ls2;
  ASSERT_TRUE(st->ReadMat("b.ls1.gamma", {D}, &ls1).ok());
  ASSERT_TRUE(st->ReadMat("b.ls2.gamma", {D}, &ls2).ok());
  Mat x = Random(T, D, 20), ref = x, h, a, m;
  n1.Forward(ref, &h);
  at.Forward(h, AttnMask::None(), nullptr, &a);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < D; ++i) ref.at(t, i) += ls1.data()[i] * a.at(t, i);
  n2.Forward(ref, &h);
  f1.Forward(h, &m);
  GeluErf(&m);
  f2.Forward(m, &a);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < D; ++i) ref.at(t, i) += ls2.data()[i] * a.at(t, i);
  blk.Forward(&x, AttnMask::None());
  EXPECT_LT(MaxAbsDiff(x, ref), 1e-6);
  // A missing LayerScale tensor is reported by name.
  ts.pop_back();
  ASSERT_TRUE(weights::WriteSafeTensors(path, ts).ok());
  ASSERT_TRUE(weights::SafeTensors::Open(path, &st).ok());
  TransformerBlock blk2;
  s = blk2.Load(*st, "b", o);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("b.ls2.gamma"), std::string::npos) << s.message();
  std::remove(path.c_str());
}

}  // namespace
}  // namespace lamem::nn
