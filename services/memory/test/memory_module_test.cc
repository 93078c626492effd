// MemoryModule: input validation and step ordering, empty vaults, vaults
// switched off, snapshot restore, VaultState, and no heap allocation per
// step in steady state.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <new>

#include <gtest/gtest.h>

#include "services/memory/memory_module.h"
#include "services/memory/test/fixture_util.h"

// GCC 12 misreads malloc/free inside a replaced operator new/delete.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

// Counts every operator new in this test binary (for the steady-state test).
static std::atomic<long> g_allocs{0};
void* operator new(size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }

namespace lamem::memory {
namespace {

class MemoryModuleTest : public ::testing::Test, protected testing::SequenceFixture {
 protected:
  void SetUp() override {
    LoadSequence();
    ASSERT_TRUE(Load(dims_, &model_).ok());
  }
  Status Load(const MemoryDims& d, std::unique_ptr<MemoryModel>* m) { return MemoryModel::Load(d, *st_, m); }

  std::unique_ptr<MemoryModel> model_;
};

TEST_F(MemoryModuleTest, EmptyVaultsCondenseQueryAndSlotsOnly) {
  MemoryModule mem(model_.get());
  MemoryReadout r;
  ASSERT_TRUE(mem.Read(0, X(0), instr_, &r).ok());
  EXPECT_EQ(r.m_short.rows(), dims_.m.n_short_latents);
  EXPECT_EQ(r.m_long.rows(), dims_.m.n_long_latents);
  EXPECT_TRUE(r.trace.short_unit_ids.empty());
  EXPECT_EQ(r.trace.short_vault_size, 0u);
  nn::Mat want, empty(0, dims_.hidden);
  model_->condenser_short().Forward(r.q_t, empty, &want);  // F_v([Q_t; T_s])
  EXPECT_EQ(nn::MaxAbsDiff(r.m_short, want), 0.0f);
}

TEST_F(MemoryModuleTest, RejectsBadShapesAndValues) {
  MemoryModule mem(model_.get());
  MemoryReadout r;
  nn::Mat short_x(dims_.n_image_tokens - 1, dims_.hidden), wide_x(dims_.n_image_tokens, dims_.hidden + 1);
  EXPECT_EQ(mem.Read(0, short_x, instr_, &r).code(), ErrorCode::kInvalidArgument);
  EXPECT_EQ(mem.Read(0, wide_x, instr_, &r).code(), ErrorCode::kInvalidArgument);
  nn::Mat bad_instr(2, dims_.hidden - 1);
  EXPECT_EQ(mem.Read(0, X(0), bad_instr, &r).code(), ErrorCode::kInvalidArgument);
  nn::Mat long_instr(dims_.max_instruction_tokens + 1, dims_.hidden);
  EXPECT_EQ(mem.Read(0, X(0), long_instr, &r).code(), ErrorCode::kOutOfRange);
  nn::Mat nan_x = X(0);
  nan_x.at(2, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(mem.Read(0, nan_x, instr_, &r).code(), ErrorCode::kNonFinite);
  EXPECT_EQ(mem.Write(0, nan_x, H(0)).code(), ErrorCode::kNonFinite);
  nn::Mat inf_h = H(0);
  inf_h.at(0, 0) = std::numeric_limits<float>::infinity();
  EXPECT_EQ(mem.Write(0, X(0), inf_h).code(), ErrorCode::kNonFinite);
  nn::Mat short_h(dims_.n_action_tokens + 1, dims_.hidden);
  EXPECT_EQ(mem.Write(0, X(0), short_h).code(), ErrorCode::kInvalidArgument);
  // Nothing was written by the failed calls, to either vault.
  EXPECT_EQ(mem.short_vault().size(), 0u);
  EXPECT_EQ(mem.long_vault().size(), 0u);
  EXPECT_EQ(mem.last_written_step(), -1);
  // An instruction with no tokens is fine (Q_con = X_t).
  nn::Mat no_instr(0, dims_.hidden);
  EXPECT_TRUE(mem.Read(0, X(0), no_instr, &r).ok());
}

TEST_F(MemoryModuleTest, StepOrdering) {
  MemoryModule mem(model_.get());
  MemoryReadout r;
  ASSERT_TRUE(mem.Read(3, X(3), instr_, &r).ok());
  ASSERT_TRUE(mem.Read(3, X(3), instr_, &r).ok());  // a repeated read changes nothing
  ASSERT_TRUE(mem.Write(3, X(3), H(3)).ok());
  EXPECT_EQ(mem.Write(3, X(3), H(3)).code(), ErrorCode::kDuplicate);
  EXPECT_EQ(mem.Write(2, X(2), H(2)).code(), ErrorCode::kOutOfOrder);
  EXPECT_EQ(mem.Write(-1, X(2), H(2)).code(), ErrorCode::kOutOfOrder);
  EXPECT_EQ(mem.Read(3, X(3), instr_, &r).code(), ErrorCode::kDuplicate);  // vaults hold step 3
  EXPECT_EQ(mem.Read(1, X(1), instr_, &r).code(), ErrorCode::kOutOfOrder);
  ASSERT_TRUE(mem.Read(7, X(7), instr_, &r).ok());  // gaps are allowed
  EXPECT_EQ(r.trace.short_vault_size, 1u);
  EXPECT_EQ(r.trace.short_unit_ids, (std::vector<int32_t>{0}));
  ASSERT_TRUE(mem.Write(7, X(7), H(7)).ok());
  EXPECT_EQ(mem.last_written_step(), 7);
  mem.Reset();
  EXPECT_EQ(mem.last_written_step(), -1);
  EXPECT_TRUE(mem.short_vault().empty());
  EXPECT_TRUE(mem.Write(0, X(0), H(0)).ok());
}

TEST_F(MemoryModuleTest, SwitchedOffVaultGivesEmptyOutputAndLeavesTheOtherUnchanged) {
  MemoryModule full(model_.get());
  MemoryDims only_long = dims_, only_short = dims_, none = dims_;
  only_long.m.use_short = false;
  only_short.m.use_long = false;
  none.m.use_short = none.m.use_long = false;
  std::unique_ptr<MemoryModel> ml, ms, mn;
  ASSERT_TRUE(Load(only_long, &ml).ok());
  ASSERT_TRUE(Load(only_short, &ms).ok());
  ASSERT_TRUE(Load(none, &mn).ok());
  MemoryModule a(ml.get()), b(ms.get()), c(mn.get());
  MemoryReadout rf, ra, rb, rc;
  for (int t = 0; t < 8; ++t) {
    ASSERT_TRUE(full.Read(t, X(t), instr_, &rf).ok());
    ASSERT_TRUE(a.Read(t, X(t), instr_, &ra).ok());
    ASSERT_TRUE(b.Read(t, X(t), instr_, &rb).ok());
    ASSERT_TRUE(c.Read(t, X(t), instr_, &rc).ok());
    EXPECT_EQ(ra.m_short.rows(), 0);
    EXPECT_EQ(ra.m_short.cols(), dims_.hidden);
    EXPECT_EQ(nn::MaxAbsDiff(ra.m_long, rf.m_long), 0.0f);
    EXPECT_EQ(rb.m_long.rows(), 0);
    EXPECT_EQ(nn::MaxAbsDiff(rb.m_short, rf.m_short), 0.0f);
    EXPECT_EQ(rc.m_short.rows() + rc.m_long.rows(), 0);
    EXPECT_TRUE(ra.trace.short_unit_ids.empty());
    EXPECT_TRUE(rb.trace.long_unit_ids.empty());
    ASSERT_TRUE(full.Write(t, X(t), H(t)).ok());
    ASSERT_TRUE(a.Write(t, X(t), H(t)).ok());
    ASSERT_TRUE(b.Write(t, X(t), H(t)).ok());
    ASSERT_TRUE(c.Write(t, X(t), H(t)).ok());
  }
  EXPECT_TRUE(a.short_vault().empty());
  EXPECT_TRUE(b.long_vault().empty());
  EXPECT_EQ(a.long_vault().size(), full.long_vault().size());
}

// raw_retrieval (Table 4): no condenser weights are needed; Read returns the
// retrieved values themselves, Z_v [k N_s x C] and Z_c [k N_a x C] in the
// trace's temporal order, k = min(K, vault size); the seeker selects exactly
// as under the weaver.
TEST_F(MemoryModuleTest, RawRetrievalReturnsTheRetrievedValuesWithoutACondenser) {
  std::vector<weights::NamedTensor> kept;
  long long numel = 0;
  for (const auto& n : st_->Names()) {
    if (n.rfind("condenser.", 0) == 0) continue;
    const auto* e = st_->Find(n);
    weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
    ASSERT_TRUE(st_->ReadF32(n, e->shape, t.values.data()).ok());
    numel += static_cast<long long>(t.values.size());
    kept.push_back(std::move(t));
  }
  const std::string path = ::testing::TempDir() + "/no_condenser.safetensors";
  ASSERT_TRUE(weights::WriteSafeTensors(path, kept).ok());
  std::unique_ptr<weights::SafeTensors> st;
  ASSERT_TRUE(weights::SafeTensors::Open(path, &st).ok());
  MemoryDims raw = dims_;
  raw.m.consumer = MemoryConsumer::kRawRetrieval;
  EXPECT_EQ(MemoryParameterCount(raw), numel);
  std::unique_ptr<MemoryModel> raw_model, full_model;
  EXPECT_EQ(MemoryModel::Load(dims_, *st, &full_model).code(), ErrorCode::kNotFound);  // the weaver needs F_v, F_c
  Status s = MemoryModel::Load(raw, *st, &raw_model);
  ASSERT_TRUE(s.ok()) << s.ToString();
  MemoryModule a(raw_model.get()), b(model_.get());
  MemoryReadout ra, rb;
  const int C = dims_.hidden;
  bool saw_partial = false, saw_full = false;
  for (int t = 0; t < xs_.rows(); ++t) {
    ASSERT_TRUE(a.Read(t, X(t), instr_, &ra).ok());
    ASSERT_TRUE(b.Read(t, X(t), instr_, &rb).ok());
    EXPECT_EQ(nn::MaxAbsDiff(ra.q_t, rb.q_t), 0.0f);
    EXPECT_TRUE(ra.trace == rb.trace) << "step " << t;
    struct Part { const nn::Mat& z; const Vault& v; const std::vector<int32_t>& ids; int rows; };
    for (const Part& p : {Part{ra.m_short, a.short_vault(), ra.trace.short_unit_ids, dims_.m.n_short_tokens},
                          Part{ra.m_long, a.long_vault(), ra.trace.long_unit_ids, dims_.n_action_tokens}}) {
      const int k = static_cast<int>(std::min<size_t>(dims_.m.top_k, p.v.size()));
      ASSERT_EQ(static_cast<int>(p.ids.size()), k);
      ASSERT_EQ(p.z.rows(), k * p.rows) << "step " << t;
      ASSERT_EQ(p.z.cols(), C);
      saw_partial |= k > 0 && k < dims_.m.top_k;
      saw_full |= k == dims_.m.top_k;
      for (int i = 0; i < k; ++i) {
        const VaultUnit* u = nullptr;
        for (size_t j = 0; j < p.v.size(); ++j)
          if (p.v.unit(j).unit_id == p.ids[i]) u = &p.v.unit(j);
        ASSERT_NE(u, nullptr);
        for (int r = 0; r < p.rows * C; ++r) ASSERT_EQ(p.z.row(i * p.rows)[r], u->value[r]) << "step " << t;
      }
    }
    ASSERT_TRUE(a.Write(t, X(t), H(t)).ok());
    ASSERT_TRUE(b.Write(t, X(t), H(t)).ok());
  }
  EXPECT_TRUE(saw_partial && saw_full);
  std::remove(path.c_str());
}

TEST_F(MemoryModuleTest, MissingWeightsAreReportedByName) {
  MemoryDims deeper = dims_;
  deeper.m.blocks = dims_.m.blocks + 1;
  std::unique_ptr<MemoryModel> m;
  const Status s = Load(deeper, &m);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("seeker.blocks." + std::to_string(dims_.m.blocks)), std::string::npos)
      << s.ToString();
  MemoryDims bad = dims_;
  bad.n_image_tokens = 24;  // not a square grid
  EXPECT_EQ(Load(bad, &m).code(), ErrorCode::kInvalidArgument);
}

TEST_F(MemoryModuleTest, RestoredVaultsContinueIdentically) {
  MemoryModule a(model_.get()), b(model_.get());
  MemoryReadout ra, rb;
  for (int t = 0; t < 10; ++t) {
    ASSERT_TRUE(a.Read(t, X(t), instr_, &ra).ok());
    ASSERT_TRUE(a.Write(t, X(t), H(t)).ok());
  }
  ASSERT_TRUE(b.Import(a.short_vault().Export(), a.long_vault().Export(), a.last_written_step()).ok());
  // A snapshot that claims a later step than the last written one is refused.
  EXPECT_EQ(b.Import(a.short_vault().Export(), a.long_vault().Export(), 5).code(), ErrorCode::kCorruptData);
  EXPECT_EQ(b.last_written_step(), 9);
  for (int t = 10; t < 16; ++t) {
    ASSERT_TRUE(a.Read(t, X(t), instr_, &ra).ok());
    ASSERT_TRUE(b.Read(t, X(t), instr_, &rb).ok());
    EXPECT_EQ(nn::MaxAbsDiff(ra.m_short, rb.m_short), 0.0f);
    EXPECT_EQ(nn::MaxAbsDiff(ra.m_long, rb.m_long), 0.0f);
    EXPECT_EQ(ra.trace.short_unit_ids, rb.trace.short_unit_ids);
    ASSERT_TRUE(a.Write(t, X(t), H(t)).ok());
    ASSERT_TRUE(b.Write(t, X(t), H(t)).ok());
  }
}

TEST_F(MemoryModuleTest, VaultStateReflectsTheVaults) {
  MemoryModule mem(model_.get());
  for (int t = 0; t < 9; ++t) ASSERT_TRUE(mem.Write(t, X(t), H(t)).ok());
  msg::VaultState vs;
  mem.FillVaultState(&vs);
  EXPECT_EQ(vs.capacity, static_cast<uint32_t>(dims_.m.capacity));
  EXPECT_EQ(vs.last_step, 8);
  EXPECT_EQ(vs.short_merges, 9u - dims_.m.capacity);
  ASSERT_EQ(vs.short_units.size(), static_cast<size_t>(dims_.m.capacity));
  int total = 0;
  for (const auto& u : vs.short_units) total += u.merged_count;
  EXPECT_EQ(total, 9);
  EXPECT_EQ(vs.short_units.back().last_step, 8);
  EXPECT_EQ(vs.long_units.front().first_step, 0);
  const VaultSummary s = mem.short_vault().Summary();
  EXPECT_FLOAT_EQ(vs.short_units[0].next_key_cosine, static_cast<float>(s.adjacent_cosines[0]));
  EXPECT_EQ(vs.short_units.back().next_key_cosine, 0.0f);
}

TEST_F(MemoryModuleTest, SteadyStateStepsDoNotAllocateOutsideGemm) {
  MemoryModule mem(model_.get());
  MemoryReadout r;
  const int steps = xs_.rows();  // the fixture is [steps, N_i * C]
  ASSERT_GT(steps, dims_.m.capacity + 4);
  std::vector<nn::Mat> x, h;
  for (int t = 0; t < steps; ++t) {
    x.push_back(X(t));
    h.push_back(H(t));
  }
  // Warm-up: the vaults fill and top-K reaches K units, so every sequence
  // length has been seen once.
  const int warm = dims_.m.capacity + 2;
  for (int t = 0; t < warm; ++t) {
    ASSERT_TRUE(mem.Read(t, x[t], instr_, &r).ok());
    ASSERT_TRUE(mem.Write(t, x[t], h[t]).ok());
  }
  const long before = g_allocs.load();
  for (int t = warm; t < steps; ++t) {
    ASSERT_TRUE(mem.Read(t, x[t], instr_, &r).ok());
    ASSERT_TRUE(mem.Write(t, x[t], h[t]).ok());
  }
  const long allocs = g_allocs.load() - before;
  // The memory code itself allocates nothing per step. lamem_nn's GEMM may
  // (oneDNN memory handles per call): measure one warm Linear call and allow
  // exactly that many per Linear call of a step (curator 4, seeker 4 per
  // block, each condenser 4 per block + proj).
  nn::Linear lin;
  lin.Set(nn::Mat(dims_.hidden, dims_.hidden), nn::Mat(1, dims_.hidden));
  nn::Mat y;
  for (int i = 0; i < 3; ++i) lin.Forward(x[0], &y);
  const long b0 = g_allocs.load();
  lin.Forward(x[0], &y);
  const long per_linear = g_allocs.load() - b0;
  const long linears_per_step = 4 + 4 * dims_.m.blocks + 2 * (4 * dims_.m.blocks + 1);
  std::printf("%d steady-state steps: %ld heap allocations (%ld per GEMM call in lamem_nn)\n", steps - warm,
              allocs, per_linear);
  EXPECT_EQ(allocs, (steps - warm) * linears_per_step * per_linear);
}

}  // namespace
}  // namespace lamem::memory
