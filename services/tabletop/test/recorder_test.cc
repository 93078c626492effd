// Demonstrations round-trip through the on-disk format (C++ writer and
// reader, and training/lamem_train/demos.py where /usr/bin/python3 exists, the
// observation_state field included), chunks are the actions that followed,
// the rotation dims are 0, observation_state is what the robot reports, and
// the statistics have the checkpoint format with q01 <= q99 and the gripper
// unmasked.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "common/subprocess.h"
#include "services/tabletop/dataset_stats.h"
#include "services/tabletop/recorder.h"
#include "services/tabletop/renderer.h"

namespace lamem::tabletop {
namespace {

std::vector<DemoEpisode> Record(int per_task) {
  std::vector<DemoEpisode> out;
  for (const auto& task : {std::string("hidden"), std::string("count")}) {
    for (int i = 0; i < per_task; ++i) {
      std::unique_ptr<TabletopEnv> env;
      EXPECT_TRUE(TabletopEnv::Create(task, 50 + i, {}, &env).ok());
      out.push_back(RecordExpert(*env, 50 + i, 112, 16));
    }
  }
  return out;
}

TEST(Recorder, RoundTripsAndChunksAreTheFollowingActions) {
  const auto eps = Record(2);
  const std::string dir = MakeTempDir("lamem-demo");
  for (bool png : {true, false}) {
    const std::string path = dir + (png ? "/png.lmdemo" : "/raw.lmdemo");
    std::unique_ptr<DemoWriter> w;
    ASSERT_TRUE(DemoWriter::Open(path, png, &w).ok());
    for (const auto& e : eps) ASSERT_TRUE(w->Write(e).ok());
    ASSERT_TRUE(w->Close().ok());
    std::vector<DemoEpisode> back;
    Status s = ReadDemos(path, &back);
    ASSERT_TRUE(s.ok()) << s.ToString();
    ASSERT_EQ(back.size(), eps.size());
    for (size_t i = 0; i < eps.size(); ++i) {
      EXPECT_EQ(back[i].task, eps[i].task);
      EXPECT_EQ(back[i].instruction, eps[i].instruction);
      EXPECT_TRUE(back[i].success);
      ASSERT_EQ(back[i].steps.size(), eps[i].steps.size());
      const size_t n = eps[i].steps.size();
      for (size_t t = 0; t < n; ++t) {
        EXPECT_EQ(back[i].steps[t].action, eps[i].steps[t].action);
        EXPECT_EQ(cv::norm(back[i].steps[t].rgb, eps[i].steps[t].rgb, cv::NORM_INF), 0) << "lossless images";
        EXPECT_EQ(back[i].steps[t].state, eps[i].steps[t].state);
        EXPECT_EQ(back[i].steps[t].objects, eps[i].steps[t].objects);
        EXPECT_EQ(back[i].steps[t].pixels, eps[i].steps[t].pixels);
        EXPECT_EQ(back[i].steps[t].observation_state, eps[i].steps[t].observation_state);
        for (size_t k = 0; k < 16; ++k) {
          if (t + k < n) EXPECT_EQ(back[i].steps[t].chunk[k], eps[i].steps[t + k].action);
        }
      }
    }
  }
  // The recorded true state is the state behind the observation: the next
  // step's fingertip is this one's plus the executed (clamped) move, its
  // gripper follows the command, and outside the intro the action is the
  // move towards the recorded waypoint (clamped to 3 cm) plus noise.
  {
    int checked = 0;
    for (const auto& e : eps) {
      for (size_t t = 0; t + 1 < e.steps.size(); ++t) {
        const auto& s = e.steps[t].state;
        const auto& next = e.steps[t + 1].state;
        ASSERT_EQ(s.size(), static_cast<size_t>(kStateDim));
        if (e.steps[t].in_intro) {
          EXPECT_EQ(next[0], s[0]);
          continue;
        }
        EXPECT_EQ(next[3], e.steps[t].action[6] > 0.5f ? 1.f : 0.f) << e.task << " t=" << t;
        for (int k = 0; k < 3; ++k) {
          const float move = std::clamp(e.steps[t].action[k], -0.05f, 0.05f);
          if (next[k] > -0.299f && next[k] < 0.299f && next[2] > 0.001f) EXPECT_NEAR(next[k], s[k] + move, 1e-5f);
          const float towards = std::clamp(s[5 + k] - s[k], -0.03f, 0.03f);
          EXPECT_NEAR(e.steps[t].action[k], towards, 0.012f) << "5 sigma of the expert's noise";
        }
        EXPECT_EQ(e.steps[t].action[6], s[8]);
        ++checked;
      }
    }
    EXPECT_GT(checked, 50);
  }
  // Step.observation_state is what the robot reports (TabletopEnv::State):
  // the recorded fingertip and the finger spacing of the recorded gripper
  // (open; closed on nothing; closed on what it holds). The expert's rotation
  // dims are exactly 0, in every action and every chunk row.
  {
    int holding = 0;
    for (const auto& e : eps) {
      for (const auto& st : e.steps) {
        ASSERT_EQ(st.observation_state.size(), 4u);
        for (int k = 0; k < 3; ++k) EXPECT_EQ(st.observation_state[k], st.state[k]);
        const float width = st.observation_state[3];
        if (st.state[3] > 0.5f) {
          EXPECT_FLOAT_EQ(width, 0.056f);
        } else if (st.state[4] < 0.5f) {
          EXPECT_FLOAT_EQ(width, 0.024f);
        } else {
          EXPECT_GE(width, 0.024f);
          EXPECT_LE(width, 0.056f);
          ++holding;
        }
        for (int k = 3; k < 6; ++k) EXPECT_EQ(st.action[k], 0.f) << e.task;
        for (const auto& row : st.chunk)
          for (int k = 3; k < 6; ++k) EXPECT_EQ(row[k], 0.f) << e.task;
      }
    }
    EXPECT_GT(holding, 0) << "hidden demos hold a cup";
  }
  // Step.objects and Step.pixels are the camera's projections of the state:
  // fingertip and waypoint from Step.state, each object's top centre from its
  // recorded position; colours index the palette; the fingertip is in view.
  {
    for (const auto& e : eps) {
      for (const auto& st : e.steps) {
        ASSERT_EQ(st.pixels.size(), static_cast<size_t>(kPixelsDim));
        ASSERT_GT(st.objects.size(), 0u);
        ASSERT_EQ(st.objects.size() % kSceneObjectDim, 0u);
        const cv::Point2f tip = Project(st.state[0], st.state[1], st.state[2], e.image_size);
        const cv::Point2f wp = Project(st.state[5], st.state[6], st.state[7], e.image_size);
        EXPECT_FLOAT_EQ(st.pixels[0], tip.x);
        EXPECT_FLOAT_EQ(st.pixels[1], tip.y);
        EXPECT_FLOAT_EQ(st.pixels[2], wp.x);
        EXPECT_FLOAT_EQ(st.pixels[3], wp.y);
        EXPECT_TRUE(tip.x >= 0 && tip.y >= 0 && tip.x < e.image_size && tip.y < e.image_size) << e.task;
        int held = 0;
        for (size_t o = 0; o < st.objects.size(); o += kSceneObjectDim) {
          const float* ob = &st.objects[o];
          const cv::Point2f uv = Project(ob[4], ob[5], ob[6], e.image_size);
          EXPECT_FLOAT_EQ(ob[2], uv.x);
          EXPECT_FLOAT_EQ(ob[3], uv.y);
          EXPECT_GE(ob[0], 0.f);
          EXPECT_LE(ob[0], 5.f);
          EXPECT_GE(ob[1], -1.f);
          EXPECT_LT(ob[1], static_cast<float>(Palette().size()));
          held += ob[8] > 0.5f;
        }
        EXPECT_EQ(held, st.state[4] > 0.5f ? 1 : 0) << "exactly the held object is marked, while holding";
      }
    }
  }
  // Truncation is detected.
  {
    std::ifstream in(dir + "/raw.lmdemo", std::ios::binary);
    std::string all((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(dir + "/cut.lmdemo", std::ios::binary) << all.substr(0, all.size() - 100);
    std::vector<DemoEpisode> back;
    EXPECT_EQ(ReadDemos(dir + "/cut.lmdemo", &back).code(), ErrorCode::kCorruptData);
    std::ofstream(dir + "/bad.lmdemo", std::ios::binary) << "NOTADEMO";
    EXPECT_EQ(ReadDemos(dir + "/bad.lmdemo", &back).code(), ErrorCode::kCorruptData);
  }
  // The Python reader agrees (episodes, steps, tasks).
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  if (src && std::ifstream("/usr/bin/python3")) {
    const std::string log = dir + "/py.log";
    ChildProcess py({"/usr/bin/python3", std::string(src) + "/training/lamem_train/demos.py", dir + "/png.lmdemo"}, log);
    ASSERT_EQ(py.Wait(std::chrono::seconds(60)), 0) << py.ReadLog();
    size_t steps = 0, objects = 0;
    for (const auto& e : eps) {
      steps += e.steps.size();
      for (const auto& st : e.steps) objects += st.objects.size() / kSceneObjectDim;
    }
    EXPECT_NE(py.ReadLog().find("episodes 4 steps " + std::to_string(steps) + " tasks count=2 hidden=2 objects " +
                                std::to_string(objects)),
              std::string::npos)
        << py.ReadLog();
    // Step.observation_state (field 11) as the reader decodes it: every
    // step's values, exactly (repr of the decoded float32).
    const std::string script =
        "import sys\n"
        "sys.path.insert(0, sys.argv[1])\n"
        "from lamem_train.demos import read_episodes\n"
        "for ep in read_episodes(sys.argv[2]):\n"
        "    for s in ep['steps']:\n"
        "        print('obs_state', ' '.join(repr(v) for v in s['observation_state']))\n";
    const std::string log2 = dir + "/py_state.log";
    ChildProcess py2({"/usr/bin/python3", "-c", script, std::string(src) + "/training", dir + "/raw.lmdemo"}, log2);
    ASSERT_EQ(py2.Wait(std::chrono::seconds(60)), 0) << py2.ReadLog();
    std::istringstream lines(py2.ReadLog());
    std::string line;
    size_t checked = 0;
    for (const auto& e : eps) {
      for (const auto& st : e.steps) {
        ASSERT_TRUE(std::getline(lines, line)) << "python printed " << checked << " steps";
        std::istringstream words(line);
        std::string tag;
        words >> tag;
        ASSERT_EQ(tag, "obs_state") << line;
        std::vector<float> got;
        for (double v; words >> v;) got.push_back(static_cast<float>(v));
        EXPECT_EQ(got, st.observation_state) << line;
        ++checked;
      }
    }
    EXPECT_EQ(checked, steps);
  }
}

// --settle: a succeeded hidden episode goes on with the cup held, rising
// to travel height (the ball under it in view), the outcome kept; the steps
// round-trip with their flag, and the chunk of the step before the success
// is the lift that followed, not a rest.
TEST(Recorder, SettleStepsGoOnAfterTheSuccessWithTheCupHeld) {
  std::unique_ptr<TabletopEnv> env, plain;
  ASSERT_TRUE(TabletopEnv::Create("hidden", 61, {}, &env).ok());
  ASSERT_TRUE(TabletopEnv::Create("hidden", 61, {}, &plain).ok());
  const DemoEpisode e = RecordExpert(*env, 61, 112, 16, 4);
  const DemoEpisode base = RecordExpert(*plain, 61, 112, 16);
  ASSERT_TRUE(e.success);
  ASSERT_EQ(e.steps.size(), base.steps.size() + 4);
  for (size_t t = 0; t < base.steps.size(); ++t) {
    EXPECT_FALSE(e.steps[t].after_success);
    EXPECT_EQ(e.steps[t].action, base.steps[t].action) << "the episode up to the success is unchanged";
  }
  const int cup = env->task().answer();
  float z = env->world().objects[cup].z;
  for (size_t t = base.steps.size(); t < e.steps.size(); ++t) {
    const DemoStep& s = e.steps[t];
    EXPECT_TRUE(s.after_success);
    EXPECT_EQ(s.state[4], 1.f) << "still holding";
    EXPECT_EQ(s.action[6], 0.f) << "the gripper stays closed";
    // Rising to travel height (13 cm), then holding there: noise (2 mm sigma) only.
    EXPECT_GT(s.action[2], s.state[2] < 0.10f ? 0.02f : -0.01f) << "at fingertip height " << s.state[2];
  }
  EXPECT_GT(z, 0.08f) << "the cup rose on after the 5 cm of the success";
  EXPECT_TRUE(env->Success());
  const size_t last = base.steps.size() - 1;
  EXPECT_GT(e.steps[last].chunk[1][2], 0.02f) << "the row after the success is the rise, not a rest";
  EXPECT_EQ(base.steps[last].chunk[1][2], 0.f);

  const float up[7] = {0, 0, 0.01f, 0, 0, 0, 0};
  std::unique_ptr<TabletopEnv> fresh;
  ASSERT_TRUE(TabletopEnv::Create("hidden", 61, {}, &fresh).ok());
  const Status refused = fresh->Settle(up);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("has not succeeded"), std::string::npos) << refused.ToString();

  const std::string path = MakeTempDir("lamem-settle") + "/settle.lmdemo";
  std::unique_ptr<DemoWriter> w;
  ASSERT_TRUE(DemoWriter::Open(path, true, &w).ok());
  ASSERT_TRUE(w->Write(e).ok());
  ASSERT_TRUE(w->Close().ok());
  std::vector<DemoEpisode> back;
  ASSERT_TRUE(ReadDemos(path, &back).ok());
  ASSERT_EQ(back.size(), 1u);
  for (size_t t = 0; t < e.steps.size(); ++t) EXPECT_EQ(back[0].steps[t].after_success, e.steps[t].after_success);

  // Where the goal is a release, nothing is added.
  for (const std::string task : {"pick_place", "stack"}) {
    std::unique_ptr<TabletopEnv> a, b;
    ASSERT_TRUE(TabletopEnv::Create(task, 61, {}, &a).ok());
    ASSERT_TRUE(TabletopEnv::Create(task, 61, {}, &b).ok());
    const DemoEpisode settled = RecordExpert(*a, 61, 112, 16, 4);
    ASSERT_TRUE(settled.success) << task;
    EXPECT_EQ(settled.steps.size(), RecordExpert(*b, 61, 112, 16).steps.size()) << task;
  }
}

TEST(DatasetStats, QuantilesInTheCheckpointFormat) {
  const auto eps = Record(3);
  auto j = DatasetStatistics(eps, "lamem_tabletop");
  const auto& a = j.at("lamem_tabletop").at("action");
  auto q01 = a.at("q01").get<std::vector<float>>(), q99 = a.at("q99").get<std::vector<float>>();
  auto mask = a.at("mask").get<std::vector<bool>>();
  ASSERT_EQ(q01.size(), 7u);
  for (int i = 0; i < 7; ++i) EXPECT_LE(q01[i], q99[i]);
  EXPECT_FALSE(mask[6]);
  EXPECT_TRUE(mask[0]);
  EXPECT_FLOAT_EQ(q01[6], 0.f);  // hidden demos close the gripper on a cup
  EXPECT_FLOAT_EQ(q99[6], 1.f);
  EXPECT_GT(q99[0], 0.02f) << "the expert moves at up to 3 cm per step";
  EXPECT_FLOAT_EQ(Quantile({1, 2, 3, 4, 5}, 0.5), 3.f);
  EXPECT_FLOAT_EQ(Quantile({0, 10}, 0.01), 0.1f);
}

}  // namespace
}  // namespace lamem::tabletop
