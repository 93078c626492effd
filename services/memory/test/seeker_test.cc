// Seeker and condenser semantics: top-K order and ties (eq. 7), the slot
// mask (eq. 6, 8): context rows never depend on the slots, slots read the
// context.
#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "services/memory/memory_module.h"
#include "services/memory/slot_mask.h"
#include "services/memory/test/fixture_util.h"

namespace lamem::memory {
namespace {

using testing::DimsFrom;
using testing::OpenFixture;
using testing::Read;

std::vector<float> Dir(double deg) {
  const double r = deg * M_PI / 180.0;
  return {float(std::cos(r)), float(std::sin(r))};
}

Vault VaultWithAngles(const std::vector<double>& deg) {
  Vault v(static_cast<uint32_t>(deg.size()), 1, 2);
  for (size_t i = 0; i < deg.size(); ++i) {
    const auto k = Dir(deg[i]);
    EXPECT_TRUE(v.Append(static_cast<int32_t>(i), k.data(), k.data()).ok());
  }
  return v;
}

TEST(TopKTest, PicksHighestCosineAndReturnsTemporalOrder) {
  // Query at 0 degrees: cosines fall with the angle.
  const Vault v = VaultWithAngles({80, 10, 170, 30, 5, 60});
  const auto q = Dir(0);
  Retrieval r;
  RetrieveTopK(q.data(), v, 3, &r);
  EXPECT_EQ(r.index, (std::vector<int>{1, 3, 4}));  // 10, 30, 5 degrees, in vault order
  ASSERT_EQ(r.score.size(), 3u);
  EXPECT_NEAR(r.score[0], std::cos(10 * M_PI / 180), 1e-6);
  EXPECT_NEAR(r.score[2], std::cos(5 * M_PI / 180), 1e-6);
}

TEST(TopKTest, TiesGoToLowerIndex) {
  // Units 1, 2 and 4 have identical keys (exact ties); K=2 keeps 1 and 2.
  const Vault v = VaultWithAngles({90, 20, 20, 120, 20});
  const auto q = Dir(0);
  Retrieval r;
  RetrieveTopK(q.data(), v, 2, &r);
  EXPECT_EQ(r.index, (std::vector<int>{1, 2}));
  RetrieveTopK(q.data(), v, 3, &r);
  EXPECT_EQ(r.index, (std::vector<int>{1, 2, 4}));
}

TEST(TopKTest, FewerUnitsThanKReturnsAllAndEmptyReturnsNone) {
  const Vault v = VaultWithAngles({170, 10});
  const auto q = Dir(0);
  Retrieval r;
  RetrieveTopK(q.data(), v, 8, &r);
  EXPECT_EQ(r.index, (std::vector<int>{0, 1}));
  EXPECT_LT(r.score[0], 0.0);
  Vault empty(4, 1, 2);
  RetrieveTopK(q.data(), empty, 8, &r);
  EXPECT_TRUE(r.index.empty());
  EXPECT_TRUE(r.score.empty());
}

TEST(SlotMaskTest, Layout) {
  std::vector<uint8_t> a;
  BuildSlotMask(3, 2, &a);
  const int n = 5;
  ASSERT_EQ(a.size(), 25u);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) EXPECT_EQ(a[i * n + j], (i >= 3 || j < 3) ? 1 : 0) << i << "," << j;
  BuildSlotMask(0, 2, &a);  // empty context: slots see each other
  EXPECT_EQ(a, (std::vector<uint8_t>{1, 1, 1, 1}));
}

class MaskingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    st_ = OpenFixture("weights.safetensors");
    ASSERT_TRUE(st_);
    dims_ = DimsFrom(*st_);
    const Status s = MemoryModel::Load(dims_, *st_, &model_);
    ASSERT_TRUE(s.ok()) << s.ToString();
    seeker_in_ = OpenFixture("seeker.safetensors");
    ASSERT_TRUE(seeker_in_);
  }
  // Largest |a-b| over rows [r0, r1) of two same-shape matrices.
  static float RowsDiff(const nn::Mat& a, const nn::Mat& b, int r0, int r1) {
    float m = 0;
    for (int r = r0; r < r1; ++r)
      for (int c = 0; c < a.cols(); ++c) m = std::max(m, std::fabs(a.at(r, c) - b.at(r, c)));
    return m;
  }
  std::unique_ptr<weights::SafeTensors> st_, seeker_in_;
  MemoryDims dims_;
  std::unique_ptr<MemoryModel> model_;
};

TEST_F(MaskingTest, QueryContextRowsIgnoreTheSlots) {
  const nn::Mat x = Read(*seeker_in_, "x"), instr = Read(*seeker_in_, "instr");
  Seeker& s = model_->seeker();
  nn::Mat q1, q2;
  s.BuildQuery(x, instr, &q1);
  const nn::Mat seq1 = s.sequence();
  nn::Mat* init = s.mutable_query_init();
  for (size_t i = 0; i < init->size(); ++i) init->data()[i] = init->data()[i] * -1.5f + 0.25f;
  s.BuildQuery(x, instr, &q2);
  const nn::Mat seq2 = s.sequence();
  const int n_ctx = x.rows() + instr.rows();
  EXPECT_LE(RowsDiff(seq1, seq2, 0, n_ctx), 1e-6f);         // Q_con rows unchanged
  EXPECT_GT(RowsDiff(seq1, seq2, n_ctx, seq1.rows()), 1e-2f);  // the slots did change
  EXPECT_GT(nn::MaxAbsDiff(q1, q2), 1e-2f);
}

TEST_F(MaskingTest, QuerySlotsReadTheContext) {
  const nn::Mat x = Read(*seeker_in_, "x"), instr = Read(*seeker_in_, "instr");
  nn::Mat x2 = x;
  x2.at(3, 5) += 1.0f;
  nn::Mat q1, q2;
  model_->seeker().BuildQuery(x, instr, &q1);
  model_->seeker().BuildQuery(x2, instr, &q2);
  EXPECT_GT(nn::MaxAbsDiff(q1, q2), 1e-4f);
}

TEST_F(MaskingTest, CondenserContextRowsIgnoreTheSlots) {
  auto cin = OpenFixture("condenser.safetensors");
  ASSERT_TRUE(cin);
  const nn::Mat q_t = Read(*cin, "q_t"), z = Read(*cin, "z_short");
  Condenser& f = model_->condenser_short();
  nn::Mat m1, m2;
  f.Forward(q_t, z, &m1);
  const nn::Mat seq1 = f.sequence();
  nn::Mat* slots = f.mutable_slots();
  for (size_t i = 0; i < slots->size(); ++i) slots->data()[i] += 0.5f * std::sin(float(i));
  f.Forward(q_t, z, &m2);
  const nn::Mat seq2 = f.sequence();
  const int n_ctx = q_t.rows() + z.rows();
  EXPECT_LE(RowsDiff(seq1, seq2, 0, n_ctx), 1e-6f);
  EXPECT_GT(nn::MaxAbsDiff(m1, m2), 1e-3f);
  // And the slots read the evidence: changing one Z row changes M.
  nn::Mat z2 = z;
  z2.at(0, 0) += 1.0f;
  f.Forward(q_t, z2, &m1);
  EXPECT_GT(nn::MaxAbsDiff(m1, m2), 1e-4f);
}

TEST_F(MaskingTest, UnitPointerFormMatchesMatrixForm) {
  auto cin = OpenFixture("condenser.safetensors");
  ASSERT_TRUE(cin);
  const nn::Mat q_t = Read(*cin, "q_t"), z = Read(*cin, "z_short");
  const int rows = dims_.m.n_short_tokens;
  std::vector<const float*> units;
  for (int r = 0; r < z.rows(); r += rows) units.push_back(z.row(r));
  nn::Mat a, b;
  model_->condenser_short().Forward(q_t, z, &a);
  model_->condenser_short().Forward(q_t, units.data(), static_cast<int>(units.size()), rows, &b);
  EXPECT_EQ(nn::MaxAbsDiff(a, b), 0.0f);
}

}  // namespace
}  // namespace lamem::memory
