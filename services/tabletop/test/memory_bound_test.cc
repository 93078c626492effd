// For every memory task the current frame does not determine the right
// action, so a policy that sees only the current frame cannot beat chance
// (docs/TABLETOP.md derives each bound):
//  - hidden, cue: after the intro the frames are byte-identical whichever cup
//    or bowl is the answer; an oracle that knows everything the frame shows
//    (the true state with the answer replaced by a guess) then behaves
//    identically under every answer and succeeds on exactly one of the three.
//  - restore: once the block has left its start, the frame is the same
//    whatever the start was; the best guess of the start lands within the
//    3 cm tolerance with the probability measured here.
//  - sequence, count: a pressed button renders exactly like an unpressed
//    one, so the frame over a button does not tell how often it was pressed.
#include <gtest/gtest.h>

#include <cmath>

#include "services/tabletop/env.h"
#include "services/tabletop/expert.h"
#include "services/tabletop/renderer.h"

namespace lamem::tabletop {
namespace {

std::unique_ptr<TabletopEnv> Make(const std::string& task, uint64_t seed, int64_t answer_seed) {
  std::unique_ptr<TabletopEnv> env;
  EXPECT_TRUE(TabletopEnv::Create(task, seed, {answer_seed}, &env).ok());
  return env;
}

bool Same(const cv::Mat& a, const cv::Mat& b) { return cv::norm(a, b, cv::NORM_INF) == 0; }

// Answer seeds giving the three different answers for (task, seed): the
// answer is Rng(answer_seed, kAnswerStream).Int(3) drawn after no other draw.
std::vector<int64_t> OneSeedPerAnswer() {
  std::vector<int64_t> by_answer(3, -1);
  for (int64_t a = 0; a < 100; ++a) {
    Rng r(static_cast<uint64_t>(a), kAnswerStream);
    int k = r.Int(3);
    if (by_answer[k] < 0) by_answer[k] = a;
  }
  return by_answer;
}

class FrameOnlyOracle : public ::testing::TestWithParam<std::string> {};

TEST_P(FrameOnlyOracle, SucceedsUnderExactlyOneOfTheThreeAnswers) {
  const auto answers = OneSeedPerAnswer();
  int total = 0, seeds = 0;
  for (uint64_t seed = 0; seed < 30; ++seed, ++seeds) {
    // The oracle's belief: the true state with a guessed answer (answer 0).
    int wins = 0;
    for (int truth = 0; truth < 3; ++truth) {
      auto env = Make(GetParam(), seed, answers[truth]);
      auto belief = Make(GetParam(), seed, answers[0]);
      auto other = Make(GetParam(), seed, answers[(truth + 1) % 3]);
      Expert oracle({.seed = seed});
      // Drive `env` and `other` (a different answer) with the oracle's actions.
      bool diverged_before_end = false;
      while (!env->Done()) {
        if (!env->in_intro() && !other->Done() && !Same(env->Render(112), other->Render(112))) diverged_before_end = true;
        auto a = oracle.Act(*belief);
        ASSERT_TRUE(env->Apply(a.data()).ok());
        ASSERT_TRUE(belief->Apply(a.data()).ok() || belief->Done());
        if (!other->Done()) ASSERT_TRUE(other->Apply(a.data()).ok());
      }
      EXPECT_FALSE(diverged_before_end) << GetParam() << " seed " << seed
                                        << ": after the intro a frame showed which answer is true";
      wins += env->Success();
    }
    EXPECT_LE(wins, 1) << "seed " << seed;
    total += wins;
  }
  std::printf("%s: frame-only oracle %d/%d = %.3f (chance 1/3)\n", GetParam().c_str(), total, 3 * seeds,
              static_cast<double>(total) / (3 * seeds));
  EXPECT_LE(total, seeds);
}

INSTANTIATE_TEST_SUITE_P(VisualMemory, FrameOnlyOracle, ::testing::Values("hidden", "cue"));

TEST(MemoryBound, RestoreFrameDoesNotShowTheStartOnceTheBlockLeft) {
  int compared = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto a = Make("restore", seed, 1000), b = Make("restore", seed, 2000);
    World wa = a->world(), wb = b->world();
    const int block = static_cast<int>(wa.objects.size()) - 1;  // drawn last, from the answer stream
    ASSERT_EQ(wa.objects[block].kind, Kind::kBlock);
    ASSERT_GT(std::hypot(wa.objects[block].x - wb.objects[block].x, wa.objects[block].y - wb.objects[block].y), 1e-3)
        << "the two answer seeds must give different starts";
    EXPECT_FALSE(Same(Render(wa, 112), Render(wb, 112)));
    for (World* w : {&wa, &wb}) {  // the block now rests on the plate
      w->objects[block].x = w->objects[0].x;
      w->objects[block].y = w->objects[0].y;
      w->objects[block].z = w->objects[0].top();
    }
    EXPECT_TRUE(Same(Render(wa, 112), Render(wb, 112))) << "seed " << seed << ": the start place is marked";
    ++compared;
  }
  EXPECT_EQ(compared, 20);
}

TEST(MemoryBound, RestoreBestGuessOfTheStartRarelyHits) {
  // Fixed layout, the start drawn from the answer stream: the chance that
  // the best single guess (searched on a 1 cm grid) is within 3 cm.
  double worst = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    std::vector<std::pair<float, float>> starts;
    for (int64_t a = 0; a < 1500; ++a) {
      auto env = Make("restore", seed, 10000 + a);
      const Object& b = env->world().objects.back();
      starts.push_back({b.x, b.y});
    }
    int best = 0;
    for (float gx = -0.23f; gx <= 0.23f; gx += 0.01f) {
      for (float gy = -0.15f; gy <= 0.21f; gy += 0.01f) {
        int hits = 0;
        for (auto [x, y] : starts) hits += std::hypot(x - gx, y - gy) <= 0.03f;
        best = std::max(best, hits);
      }
    }
    worst = std::max(worst, static_cast<double>(best) / starts.size());
  }
  std::printf("restore: best single guess of the start hits %.3f (worst layout of 10)\n", worst);
  EXPECT_LT(worst, 0.08);
}

TEST(MemoryBound, PressedButtonsLookUnpressed) {
  for (const std::string task : {"sequence", "count"}) {
    for (uint64_t seed = 0; seed < 20; ++seed) {
      auto env = Make(task, seed, -1);
      Expert expert({.seed = seed});
      // Run until the first press, then compare the frame with the same
      // world where that button was never (or three times) pressed.
      while (!env->Done()) {
        ASSERT_TRUE(env->Apply(expert.Act(*env).data()).ok());
        bool pressed = false;
        for (const auto& o : env->world().objects) pressed |= o.kind == Kind::kButton && o.presses > 0;
        if (pressed) break;
      }
      World w = env->world(), never = w, thrice = w;
      for (auto& o : never.objects) if (o.kind == Kind::kButton) o.presses = 0, o.armed = true;
      for (auto& o : thrice.objects) if (o.kind == Kind::kButton && o.presses > 0) o.presses = 3;
      const cv::Mat img = Render(w, 112);
      EXPECT_TRUE(Same(img, Render(never, 112))) << task << " seed " << seed;
      EXPECT_TRUE(Same(img, Render(thrice, 112))) << task << " seed " << seed;
    }
  }
}

}  // namespace
}  // namespace lamem::tabletop
