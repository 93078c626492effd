// UnackedWrites: which VaultStates drop, keep or resend the reasoner's copy
// of an episode's latest ActionTokens (the memory's lost-write recovery).
#include "services/reasoner/unacked_writes.h"

#include <gtest/gtest.h>

namespace lamem::reasoner {
namespace {

msg::ActionTokens Tokens(int64_t episode, int32_t step) {
  msg::ActionTokens a;
  a.episode_id = episode;
  a.step = step;
  a.seed = 100 + step;
  return a;
}

msg::VaultState State(int64_t episode, int32_t last_step, int64_t stamp_ns, bool open = true) {
  msg::VaultState v;
  v.episode_id = episode;
  v.last_step = last_step;
  v.stamp_ns = stamp_ns;
  v.open = open;
  return v;
}

TEST(UnackedWrites, AWrittenStepDropsTheCopy) {
  UnackedWrites u;
  u.Sent(Tokens(7, 3), 1000);
  EXPECT_EQ(u.OnVaultState(State(7, 3, 2000), 2500), nullptr);
  EXPECT_EQ(u.size(), 0u);
  // Nothing is held any more: even a state that is behind resends nothing.
  EXPECT_EQ(u.OnVaultState(State(7, 1, 3000), 3500), nullptr);
}

TEST(UnackedWrites, AnOlderStateDeliveredLateKeepsTheCopyWithoutResending) {
  UnackedWrites u;
  u.Sent(Tokens(7, 3), 1000);
  EXPECT_EQ(u.OnVaultState(State(7, 2, 900), 1100), nullptr);  // step 2's state, published before step 3 went out
  EXPECT_EQ(u.size(), 1u);
}

TEST(UnackedWrites, ANewerStateThatIsBehindResendsOnce) {
  UnackedWrites u;
  u.Sent(Tokens(7, 3), 1000);
  u.Sent(Tokens(8, 5), 1000);
  const msg::ActionTokens* again = u.OnVaultState(State(7, 2, 5000), 5100);  // a restarted memory at step 2
  ASSERT_NE(again, nullptr);
  EXPECT_EQ(again->episode_id, 7);
  EXPECT_EQ(again->step, 3);
  EXPECT_EQ(again->seed, 103);
  // The same state again (e.g. a second copy in flight) does not resend; a newer one does.
  EXPECT_EQ(u.OnVaultState(State(7, 2, 5000), 5200), nullptr);
  EXPECT_NE(u.OnVaultState(State(7, 2, 6000), 6100), nullptr);
  // The other episode is untouched, and the write's acknowledgement finally drops it.
  EXPECT_EQ(u.OnVaultState(State(7, 3, 7000), 7100), nullptr);
  EXPECT_EQ(u.size(), 1u);
}

TEST(UnackedWrites, EndedEpisodesAndLateRetriesOfOlderSteps) {
  UnackedWrites u;
  u.Sent(Tokens(7, 3), 1000);
  u.Sent(Tokens(7, 2), 1200);  // a retry of step 2 answered late: step 3's copy stays
  const msg::ActionTokens* again = u.OnVaultState(State(7, 1, 5000), 5100);
  ASSERT_NE(again, nullptr);
  EXPECT_EQ(again->step, 3);
  EXPECT_EQ(u.OnVaultState(State(7, 1, 6000, false), 6100), nullptr);  // closed
  EXPECT_EQ(u.size(), 0u);
  u.Sent(Tokens(9, 0), 1000);
  u.EndEpisode(9);
  EXPECT_EQ(u.size(), 0u);
}

TEST(UnackedWrites, BoundedByEpisodesDroppingTheOldestSent) {
  UnackedWrites u(2);
  u.Sent(Tokens(1, 0), 300);
  u.Sent(Tokens(2, 0), 100);
  u.Sent(Tokens(3, 0), 200);  // evicts episode 2, sent first
  EXPECT_EQ(u.size(), 2u);
  EXPECT_EQ(u.OnVaultState(State(2, -1, 1000), 1100), nullptr);
  EXPECT_NE(u.OnVaultState(State(1, -1, 1000), 1100), nullptr);
  EXPECT_NE(u.OnVaultState(State(3, -1, 1000), 1100), nullptr);
}

}  // namespace
}  // namespace lamem::reasoner

namespace lamem::reasoner {
namespace {

// Two memory replicas acknowledge the same write: the first VaultState at
// the step drops the copy; a later one of a replica still behind (it is
// catching up) resends nothing, as there is nothing held.
TEST(UnackedWrites, ReplicasAcknowledgingTheSameWrite) {
  UnackedWrites u;
  u.Sent(Tokens(7, 3), 1000);
  EXPECT_EQ(u.OnVaultState(State(7, 3, 2000), 2100), nullptr);  // replica A
  EXPECT_EQ(u.OnVaultState(State(7, 3, 2001), 2200), nullptr);  // replica B, same state
  EXPECT_EQ(u.OnVaultState(State(7, 1, 3000), 3100), nullptr);  // a replica behind
  EXPECT_EQ(u.size(), 0u);
  // The other order: the behind replica first resends (harmless: a repeated
  // write is ignored), then the caught-up one drops the copy.
  u.Sent(Tokens(8, 5), 4000);
  EXPECT_NE(u.OnVaultState(State(8, 4, 5000), 5100), nullptr);
  EXPECT_EQ(u.OnVaultState(State(8, 5, 5200), 5300), nullptr);
  EXPECT_EQ(u.size(), 0u);
}

}  // namespace
}  // namespace lamem::reasoner
