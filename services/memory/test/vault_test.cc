// Vault merge behaviour (eq. 4-5): capacity, ties, counts, step ranges,
// cosines, snapshot round trip and input validation.
#include "services/memory/vault.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

namespace lamem::memory {
namespace {

// A 2-D unit key pointing at `deg` degrees.
std::vector<float> Dir(double deg) {
  const double r = deg * M_PI / 180.0;
  return {float(std::cos(r)), float(std::sin(r))};
}

TEST(VaultTest, CosineMatchesDefinition) {
  const float a[3] = {1, 2, 3}, b[3] = {-2, 0.5f, 4}, z[3] = {0, 0, 0};
  const double want = (1 * -2 + 2 * 0.5 + 3 * 4) / (std::sqrt(14.0) * std::sqrt(4 + 0.25 + 16));
  EXPECT_NEAR(Cosine(a, b, 3), want, 1e-12);
  EXPECT_EQ(Cosine(a, z, 3), 0.0);  // clamped denominator, no NaN
}

TEST(VaultTest, NoMergeUpToCapacity) {
  Vault v(3, 2, 2);
  for (int s = 0; s < 3; ++s) {
    const auto k = Dir(s * 40);
    const std::vector<float> val = {float(s), 0, 0, float(s)};
    int32_t id = -1;
    ASSERT_TRUE(v.Append(s, k.data(), val.data(), &id).ok());
    EXPECT_EQ(id, s);
  }
  const VaultSummary sum = v.Summary();
  EXPECT_EQ(sum.size, 3u);
  EXPECT_EQ(sum.merges, 0u);
  ASSERT_EQ(sum.adjacent_cosines.size(), 2u);
  EXPECT_NEAR(sum.adjacent_cosines[0], std::cos(40 * M_PI / 180), 1e-6);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(sum.units[i].first_step, i);
    EXPECT_EQ(sum.units[i].last_step, i);
    EXPECT_EQ(sum.units[i].merged_count, 1);
  }
}

TEST(VaultTest, MergesMostSimilarAdjacentPairByAveraging) {
  Vault v(3, 1, 2);
  // Angles 0, 90, 100, 180: the pair (90, 100) is the most similar.
  const double ang[4] = {0, 90, 100, 180};
  std::vector<std::vector<float>> vals;
  for (int s = 0; s < 4; ++s) {
    const auto k = Dir(ang[s]);
    vals.push_back({float(10 * s), float(-s)});
    ASSERT_TRUE(v.Append(10 + s, k.data(), vals.back().data()).ok());
  }
  ASSERT_EQ(v.size(), 3u);
  const VaultUnit& m = v.unit(1);
  EXPECT_EQ(m.first_step, 11);
  EXPECT_EQ(m.last_step, 12);
  EXPECT_EQ(m.merged_count, 2);
  EXPECT_EQ(m.unit_id, 4);  // fresh id after raw ids 0..3
  const auto k1 = Dir(90), k2 = Dir(100);
  EXPECT_EQ(m.key[0], (k1[0] + k2[0]) * 0.5f);
  EXPECT_EQ(m.key[1], (k1[1] + k2[1]) * 0.5f);
  EXPECT_EQ(m.value[0], 15.0f);
  EXPECT_EQ(m.value[1], -1.5f);
  EXPECT_EQ(v.unit(0).unit_id, 0);
  EXPECT_EQ(v.unit(2).unit_id, 3);
  EXPECT_EQ(v.unit(2).first_step, 13);
  EXPECT_EQ(v.Summary().merges, 1u);
}

TEST(VaultTest, TieGoesToEarliestPair) {
  Vault v(2, 1, 2);
  // Three identical keys: both adjacent cosines are exactly 1, a true tie,
  // and eq. 4's argmax must take the earliest pair.
  const std::vector<float> k0 = {1, 0};
  const float one[2] = {1, 0};
  ASSERT_TRUE(v.Append(0, k0.data(), one).ok());
  ASSERT_TRUE(v.Append(1, k0.data(), one).ok());
  ASSERT_TRUE(v.Append(2, k0.data(), one).ok());
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v.unit(0).first_step, 0);
  EXPECT_EQ(v.unit(0).last_step, 1);
  EXPECT_EQ(v.unit(1).first_step, 2);
  EXPECT_EQ(v.unit(1).merged_count, 1);
}

TEST(VaultTest, LongRunKeepsCapacityCountsAndOrder) {
  const uint32_t cap = 4, rows = 3, dim = 5;
  Vault v(cap, rows, dim);
  std::vector<float> val(rows * dim);
  uint32_t seed = 7;
  auto rnd = [&] {
    seed = seed * 1664525u + 1013904223u;
    return float(seed >> 8) / float(1 << 24) - 0.5f;
  };
  for (int s = 0; s < 24; ++s) {
    for (auto& x : val) x = rnd();
    ASSERT_TRUE(v.AppendMeanKey(s, val.data()).ok());
    ASSERT_LE(v.size(), cap);
    const VaultSummary sum = v.Summary();
    int total = 0;
    for (size_t i = 0; i < sum.units.size(); ++i) {
      total += sum.units[i].merged_count;
      EXPECT_LE(sum.units[i].first_step, sum.units[i].last_step);
      if (i > 0) {
        EXPECT_EQ(sum.units[i].first_step, sum.units[i - 1].last_step + 1);
      }
      // Without gaps in the steps a unit holds exactly its range.
      EXPECT_EQ(sum.units[i].merged_count, sum.units[i].last_step - sum.units[i].first_step + 1);
    }
    EXPECT_EQ(total, s + 1);
    EXPECT_EQ(sum.units.front().first_step, 0);
    EXPECT_EQ(sum.units.back().last_step, s);
    EXPECT_EQ(sum.merges, s + 1 > int(cap) ? uint32_t(s + 1 - cap) : 0u);
  }
}

TEST(VaultTest, MeanKeyIsRowMean) {
  Vault v(2, 2, 3);
  const float val[6] = {1, 2, 3, 3, 6, -3};
  ASSERT_TRUE(v.AppendMeanKey(0, val).ok());
  EXPECT_EQ(v.unit(0).key, (std::vector<float>{2, 4, 0}));
}

TEST(VaultTest, RejectsBadInput) {
  EXPECT_THROW(Vault(0, 1, 1), std::invalid_argument);
  Vault v(2, 1, 2);
  const float k[2] = {1, 0};
  ASSERT_TRUE(v.Append(5, k, k).ok());
  EXPECT_EQ(v.Append(5, k, k).code(), ErrorCode::kDuplicate);
  EXPECT_EQ(v.Append(4, k, k).code(), ErrorCode::kOutOfOrder);
  EXPECT_EQ(v.Append(-1, k, k).code(), ErrorCode::kOutOfOrder);
  const float nan[2] = {std::numeric_limits<float>::quiet_NaN(), 0};
  EXPECT_EQ(v.Append(6, nan, k).code(), ErrorCode::kNonFinite);
  EXPECT_EQ(v.Append(6, k, nan).code(), ErrorCode::kNonFinite);
  EXPECT_EQ(v.size(), 1u);
  EXPECT_EQ(v.last_step(), 5);
}

TEST(VaultTest, ExportImportIsBitExact) {
  Vault a(3, 2, 4);
  std::vector<float> val(8);
  for (int s = 0; s < 9; ++s) {
    for (int i = 0; i < 8; ++i) val[i] = std::sin(0.37f * s + 1.3f * i) * 1e-3f + 1e-7f * i;
    ASSERT_TRUE(a.AppendMeanKey(2 * s, val.data()).ok());
  }
  const VaultSnapshot snap = a.Export();
  Vault b(3, 2, 4);
  ASSERT_TRUE(b.Import(snap).ok());
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(0, std::memcmp(a.unit(i).key.data(), b.unit(i).key.data(), 4 * sizeof(float)));
    EXPECT_EQ(0, std::memcmp(a.unit(i).value.data(), b.unit(i).value.data(), 8 * sizeof(float)));
    EXPECT_EQ(a.unit(i).unit_id, b.unit(i).unit_id);
    EXPECT_EQ(a.unit(i).merged_count, b.unit(i).merged_count);
  }
  // Both continue identically.
  ASSERT_TRUE(a.AppendMeanKey(100, val.data()).ok());
  ASSERT_TRUE(b.AppendMeanKey(100, val.data()).ok());
  EXPECT_EQ(a.Export().units.back().unit_id, b.Export().units.back().unit_id);
  EXPECT_EQ(a.Summary().merges, b.Summary().merges);
}

TEST(VaultTest, ImportRejectsInconsistentSnapshots) {
  Vault a(3, 1, 2);
  const float k[2] = {1, 0}, k2[2] = {0, 1};
  ASSERT_TRUE(a.Append(0, k, k).ok());
  ASSERT_TRUE(a.Append(3, k2, k2).ok());
  const VaultSnapshot good = a.Export();
  Vault b(3, 1, 2);
  auto expect_bad = [&](VaultSnapshot s) {
    EXPECT_EQ(b.Import(s).code(), ErrorCode::kCorruptData);
    EXPECT_EQ(b.size(), 0u);  // unchanged
  };
  VaultSnapshot s = good;
  s.dim = 3;
  expect_bad(s);
  s = good;
  s.units[1].first_step = 0;
  s.units[1].last_step = 0;
  expect_bad(s);  // overlapping steps
  s = good;
  s.units[1].unit_id = s.units[0].unit_id;
  expect_bad(s);  // duplicate id
  s = good;
  s.units[0].merged_count = 2;  // covers one step only
  expect_bad(s);
  s = good;
  s.units[0].value.pop_back();
  expect_bad(s);
  s = good;
  s.units[0].key[0] = std::numeric_limits<float>::infinity();
  expect_bad(s);
  s = good;
  s.units.push_back(s.units[1]);
  s.units.push_back(s.units[1]);
  expect_bad(s);  // over capacity
  ASSERT_TRUE(b.Import(good).ok());
  EXPECT_EQ(b.size(), 2u);
}

}  // namespace
}  // namespace lamem::memory
