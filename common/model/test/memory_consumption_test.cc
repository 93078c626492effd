// MemoryConsumption: the factory picks one implementation per memory.consumer,
// and each answers the serving path's questions as docs/MODEL.md "Memory
// consumers" says (rows of eq. 7 / eq. 8, woven into S_t by eq. 9 or handed
// to the action expert).
#include "common/model/memory_consumption.h"

#include <gtest/gtest.h>

#include <string>

namespace lamem {
namespace {

// N_s = 4, K = 3, L_s = 2, L_l = 5, N_a = 6.
ModelConfig Config(MemoryConsumer consumer, bool use_short = true, bool use_long = true) {
  ModelConfig c;
  c.llm.n_action_queries = 6;
  c.memory.n_short_tokens = 4;
  c.memory.top_k = 3;
  c.memory.n_short_latents = 2;
  c.memory.n_long_latents = 5;
  c.memory.use_short = use_short;
  c.memory.use_long = use_long;
  c.memory.consumer = consumer;
  return c;
}

void ExpectRows(ConditioningRows r, int min, int max, int unit, const std::string& what) {
  EXPECT_EQ(r.min, min) << what;
  EXPECT_EQ(r.max, max) << what;
  if (max > 0) {
    EXPECT_EQ(r.unit, unit) << what;
  }
}

TEST(MemoryConsumption, WovenMemoryIsThePapersDesign) {
  const auto m = MemoryConsumption::Create(Config(MemoryConsumer::kWeaver));
  EXPECT_STREQ(m->name(), "weaver");
  EXPECT_TRUE(m->Condenses());
  EXPECT_TRUE(m->Weaves());
  EXPECT_FALSE(m->ToActionExpert());
  ExpectRows(m->ReadRows(false), 2, 2, 1, "M_short");
  ExpectRows(m->ReadRows(true), 5, 5, 1, "M_long");
  ExpectRows(m->WovenRows(false), 2, 2, 1, "woven short");
  ExpectRows(m->WovenRows(true), 5, 5, 1, "woven long");
  ExpectRows(m->PolicyRows(false), 0, 0, 1, "policy short");
  ExpectRows(m->PolicyRows(true), 0, 0, 1, "policy long");
  EXPECT_EQ(m->NumWovenTokens(), 7);
  EXPECT_EQ(m->PolicySlots(), 0);
}

TEST(MemoryConsumption, PolicySideMemoryCondensesForTheActionExpert) {
  const auto m = MemoryConsumption::Create(Config(MemoryConsumer::kPolicySide));
  EXPECT_STREQ(m->name(), "policy_side");
  EXPECT_TRUE(m->Condenses());
  EXPECT_FALSE(m->Weaves());
  EXPECT_TRUE(m->ToActionExpert());
  ExpectRows(m->ReadRows(false), 2, 2, 1, "M_short");
  ExpectRows(m->WovenRows(false), 0, 0, 1, "woven short");
  ExpectRows(m->PolicyRows(false), 2, 2, 1, "policy short");
  ExpectRows(m->PolicyRows(true), 5, 5, 1, "policy long");
  EXPECT_EQ(m->NumWovenTokens(), 0);
  EXPECT_EQ(m->PolicySlots(), 7);
  EXPECT_FALSE(m->WeavesVault(false));
}

TEST(MemoryConsumption, RawRetrievalConditioningHandsOnTheRetrievedUnits) {
  const auto m = MemoryConsumption::Create(Config(MemoryConsumer::kRawRetrieval));
  EXPECT_STREQ(m->name(), "raw_retrieval");
  EXPECT_FALSE(m->Condenses());
  EXPECT_FALSE(m->Weaves());
  EXPECT_TRUE(m->ToActionExpert());
  ExpectRows(m->ReadRows(false), 0, 12, 4, "Z_v");  // k N_s, k <= K
  ExpectRows(m->ReadRows(true), 0, 18, 6, "Z_c");   // k N_a
  ExpectRows(m->WovenRows(true), 0, 0, 1, "woven long");
  ExpectRows(m->PolicyRows(false), 0, 12, 4, "policy short");
  ExpectRows(m->PolicyRows(true), 0, 18, 6, "policy long");
  EXPECT_EQ(m->PolicySlots(), 30);
}

TEST(MemoryConsumption, WovenRawUnitsWeaveTheRetrievedUnits) {
  const auto m = MemoryConsumption::Create(Config(MemoryConsumer::kWeaverRaw));
  EXPECT_STREQ(m->name(), "weaver_raw");
  EXPECT_FALSE(m->Condenses());
  EXPECT_TRUE(m->Weaves());
  EXPECT_FALSE(m->ToActionExpert());
  ExpectRows(m->WovenRows(false), 0, 12, 4, "woven Z_v");
  ExpectRows(m->WovenRows(true), 0, 18, 6, "woven Z_c");
  ExpectRows(m->PolicyRows(false), 0, 0, 1, "policy short");
  EXPECT_EQ(m->NumWovenTokens(), 30);
  EXPECT_TRUE(m->WeavesVault(true));
}

TEST(MemoryConsumption, AVaultSwitchedOffHasNoRowsAnywhere) {
  for (MemoryConsumer k : {MemoryConsumer::kWeaver, MemoryConsumer::kPolicySide, MemoryConsumer::kRawRetrieval,
                           MemoryConsumer::kWeaverRaw}) {
    const auto m = MemoryConsumption::Create(Config(k, /*use_short=*/false, /*use_long=*/true));
    const std::string name = MemoryConsumerName(k);
    EXPECT_FALSE(m->VaultOn(false)) << name;
    EXPECT_FALSE(m->WeavesVault(false)) << name;
    ExpectRows(m->ReadRows(false), 0, 0, 1, name + " read");
    ExpectRows(m->WovenRows(false), 0, 0, 1, name + " woven");
    ExpectRows(m->PolicyRows(false), 0, 0, 1, name + " policy");
    const auto off = MemoryConsumption::Create(Config(k, false, false));
    EXPECT_FALSE(off->ToActionExpert()) << name;  // both vaults off: no policy_memory.* to load
    EXPECT_EQ(off->NumWovenTokens() + off->PolicySlots(), 0) << name;
  }
}

// The ModelConfig shorthands are the interface's answers.
TEST(MemoryConsumption, ModelConfigShorthandsAgree) {
  for (MemoryConsumer k : {MemoryConsumer::kWeaver, MemoryConsumer::kPolicySide, MemoryConsumer::kRawRetrieval,
                           MemoryConsumer::kWeaverRaw}) {
    for (int vaults = 0; vaults < 4; ++vaults) {
      const ModelConfig c = Config(k, vaults & 1, vaults & 2);
      const auto m = MemoryConsumption::Create(c);
      const std::string what = std::string(MemoryConsumerName(k)) + " vaults " + std::to_string(vaults);
      EXPECT_EQ(c.WeavesMemory(), m->Weaves()) << what;
      EXPECT_EQ(c.RawMemory(), !m->Condenses()) << what;
      EXPECT_EQ(c.MemoryToActionExpert(), m->ToActionExpert()) << what;
      EXPECT_EQ(c.NumMemoryTokens(), m->NumWovenTokens()) << what;
      EXPECT_EQ(c.PolicyMemorySlots(), m->PolicySlots()) << what;
      EXPECT_EQ(c.MemoryShortRows().max, m->ReadRows(false).max) << what;
      EXPECT_EQ(c.MemoryLongRows().max, m->ReadRows(true).max) << what;
      EXPECT_EQ(c.PolicyMemoryShortRows().max, m->PolicyRows(false).max) << what;
      EXPECT_EQ(c.PolicyMemoryLongRows().max, m->PolicyRows(true).max) << what;
    }
  }
}

}  // namespace
}  // namespace lamem
