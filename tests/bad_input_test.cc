// Bad input at every service, sent over DDS while a good episode runs:
// each gets a ServiceError naming the stage and the field, the good episode
// completes with exactly the in-process actions, and nothing reaches a vault.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <thread>

#include "common/model/config.h"
#include "common/transport/topics.h"
#include "services/robot/inprocess_policy.h"
#include "services/robot/robot_client.h"
#include "tests/support/collector.h"
#include "tests/support/pipeline_fixture.h"
#include "tests/support/samples.h"
#include "tests/support/test_domain.h"

namespace lamem {
namespace {

using namespace std::chrono_literals;

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(LoadConfig(testing::TinyCheckpoint() + "/config.json", &cfg_).ok());
    domain_ = testing::ClaimTestDomain();
    procs_ = std::make_unique<testing::PipelineProcesses>(domain_, testing::TinyCheckpoint(),
                                                          MakeTempDir("lamem-badinput"));
    procs_->Start(testing::PipelineProcesses::AllOn("cyclone"));
    transport::Options o;
    o.domain_id = domain_;
    p_ = transport::Participant::Create(o);
    errors_ = p_->CreateReader<msg::ServiceError>(topics::kServiceError.name, topics::kServiceError.qos,
                                                  err_.Callback());
    tokens_ = p_->CreateReader<msg::MemoryTokens>(topics::kMemoryTokens.name, topics::kMemoryTokens.qos,
                                                  mem_.Callback());
    vaults_ = p_->CreateReader<msg::VaultState>(topics::kVaultState.name, topics::kVaultState.qos, vs_.Callback());
    obs_ = p_->CreateWriter<msg::Observation>(topics::kObservation.name, topics::kObservation.qos);
    enc_ = p_->CreateWriter<msg::EncodedObservation>(topics::kEncodedObservation.name, topics::kEncodedObservation.qos);
    act_ = p_->CreateWriter<msg::ActionTokens>(topics::kActionTokens.name, topics::kActionTokens.qos);
    memw_ = p_->CreateWriter<msg::MemoryTokens>(topics::kMemoryTokens.name, topics::kMemoryTokens.qos);
    ctl_ = p_->CreateWriter<msg::EpisodeControl>(topics::kEpisodeControl.name, topics::kEpisodeControl.qos);
    client_ = std::make_unique<robot::RobotClient>(*p_, robot::RobotClientConfig{});
    ASSERT_TRUE(client_->WaitForPipeline(90s)) << procs_->Logs();
    std::this_thread::sleep_for(300ms);  // let our raw writers finish matching too
  }

  // Waits for a ServiceError of (episode, stage, code) whose message contains `field`.
  ::testing::AssertionResult ExpectError(int64_t ep, const std::string& stage, ErrorCode code,
                                         const std::string& field) {
    msg::ServiceError e;
    bool ok = err_.WaitFor(
        [&](const msg::ServiceError& m) {
          return m.episode_id == ep && m.stage == stage && m.code == static_cast<int32_t>(code) &&
                 m.message.find(field) != std::string::npos;
        },
        10s, &e);
    if (ok) return ::testing::AssertionSuccess();
    std::string seen;
    for (const auto& m : err_.Items()) {
      seen += "  ep=" + std::to_string(m.episode_id) + " " + m.stage + " " + std::to_string(m.code) + " " + m.message + "\n";
    }
    return ::testing::AssertionFailure() << "no " << ErrorCodeName(code) << " from " << stage << " about '" << field
                                         << "' for episode " << ep << "; seen:\n" << seen;
  }

  msg::EncodedObservation Encoded(int64_t ep, int32_t step) {
    msg::EncodedObservation e;
    e.episode_id = ep;
    e.step = step;
    e.seed = 5;
    e.visual_tokens = testing::MakeTensor(ep * 100 + step, static_cast<uint32_t>(cfg_.NumPatches()),
                                          static_cast<uint32_t>(cfg_.llm.hidden));
    e.instruction_tokens = testing::MakeTensor(ep, 12, static_cast<uint32_t>(cfg_.llm.hidden));
    e.state_tokens = Tensor::Zeros(DType::kF32, {0, static_cast<uint32_t>(cfg_.llm.hidden)});  // no state declared
    return e;
  }
  msg::ActionTokens Tokens(int64_t ep, int32_t step) {
    msg::ActionTokens a;
    a.episode_id = ep;
    a.step = step;
    a.seed = 3;
    a.action_tokens = testing::MakeTensor(ep + step, static_cast<uint32_t>(cfg_.llm.n_action_queries),
                                          static_cast<uint32_t>(cfg_.llm.hidden));
    return a;
  }
  void Start(int64_t ep) {
    msg::EpisodeControl c;
    c.episode_id = ep;
    c.command = static_cast<uint8_t>(msg::EpisodeCommand::kStart);
    c.instruction = "press the buttons";
    ctl_->Write(c);
  }

  ModelConfig cfg_;
  uint32_t domain_ = 0;
  std::unique_ptr<testing::PipelineProcesses> procs_;
  std::unique_ptr<transport::Participant> p_;
  testing::Collector<msg::ServiceError> err_;
  testing::Collector<msg::MemoryTokens> mem_;
  testing::Collector<msg::VaultState> vs_;
  std::unique_ptr<transport::Reader<msg::ServiceError>> errors_;
  std::unique_ptr<transport::Reader<msg::MemoryTokens>> tokens_;
  std::unique_ptr<transport::Reader<msg::VaultState>> vaults_;
  std::unique_ptr<transport::Writer<msg::Observation>> obs_;
  std::unique_ptr<transport::Writer<msg::EncodedObservation>> enc_;
  std::unique_ptr<transport::Writer<msg::ActionTokens>> act_;
  std::unique_ptr<transport::Writer<msg::MemoryTokens>> memw_;
  std::unique_ptr<transport::Writer<msg::EpisodeControl>> ctl_;
  std::unique_ptr<robot::RobotClient> client_;
};

TEST_F(BadInput, EveryServiceRejectsAndTheGoodEpisodeIsUnaffected) {
  // The good episode runs throughout.
  robot::EpisodeResult good;
  std::thread robot([&] { good = client_->RunEpisode(500, 21, 21, 12); });

  // Encoder: a raw image of the wrong size, garbage instruction bytes, an unknown format.
  msg::Observation o = testing::MakeSample<msg::Observation>(1, 112 * 112 * 3);
  o.episode_id = 901;
  o.width = 112;
  o.height = 112;
  o.image.resize(112 * 112 * 3 - 5);
  obs_->Write(o);
  EXPECT_TRUE(ExpectError(901, "encoder", ErrorCode::kInvalidArgument, "image"));
  o.episode_id = 902;
  o.image.resize(112 * 112 * 3);
  o.instruction = "pick \xff\xfe up";
  obs_->Write(o);
  EXPECT_TRUE(ExpectError(902, "encoder", ErrorCode::kInvalidArgument, "instruction"));
  o.episode_id = 903;
  o.instruction = "pick it up";
  o.image_format = 7;
  obs_->Write(o);
  EXPECT_TRUE(ExpectError(903, "encoder", ErrorCode::kInvalidArgument, "image_format"));
  // A non-finite state is refused at the edge, whether or not the checkpoint reads one.
  o.episode_id = 911;
  o.image_format = 0;
  o.state = {0.1f, std::numeric_limits<float>::quiet_NaN(), 0.2f, 0.056f};
  obs_->Write(o);
  EXPECT_TRUE(ExpectError(911, "encoder", ErrorCode::kNonFinite, "observation.state[1]"));
  // A 40-byte PNG that claims 8192 x 8192 (192 MB decoded) is refused from its header, before any decoding.
  o.episode_id = 921;
  o.state.clear();
  o.image_format = static_cast<uint8_t>(msg::ImageFormat::kPng);
  o.image = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n', 0, 0, 0, 13, 'I', 'H', 'D', 'R',
             0, 0, 0x20, 0, 0, 0, 0x20, 0, 8, 2, 0, 0, 0, 0x12, 0x34, 0x56, 0x78, 0, 0, 0, 0, 'I', 'E', 'N'};
  obs_->Write(o);
  EXPECT_TRUE(ExpectError(921, "encoder", ErrorCode::kOutOfRange, "PNG header's width/height: 8192x8192"));
  // EpisodeControl strings are checked like instructions: invalid UTF-8, control bytes, over 1024 bytes.
  {
    msg::EpisodeControl c;
    c.command = static_cast<uint8_t>(msg::EpisodeCommand::kStart);
    c.episode_id = 922;
    c.instruction = "stack \xc0\xaf the blocks";
    ctl_->Write(c);
    EXPECT_TRUE(ExpectError(922, "memory", ErrorCode::kInvalidArgument, "episode_control.instruction: invalid UTF-8"));
    c.episode_id = 923;
    c.instruction = "stack the blocks";
    c.task = "stack\x1b[31m";
    ctl_->Write(c);
    EXPECT_TRUE(ExpectError(923, "memory", ErrorCode::kInvalidArgument, "episode_control.task"));
    c.episode_id = 924;
    c.task.clear();
    c.instruction = std::string(100000, 'a');
    ctl_->Write(c);
    EXPECT_TRUE(ExpectError(924, "memory", ErrorCode::kOutOfRange, "episode_control.instruction"));
    // None of them was opened: a later observation of one is not served.
    enc_->Write(Encoded(922, 0));
    EXPECT_TRUE(ExpectError(922, "memory", ErrorCode::kUnknownEpisode, "never started"));
  }

  // Memory and reasoner: mis-shaped and NaN-laden visual tokens.
  Start(904);
  msg::EncodedObservation e = Encoded(904, 0);
  e.visual_tokens.shape[1] -= 1;
  enc_->Write(e);
  EXPECT_TRUE(ExpectError(904, "memory", ErrorCode::kInvalidArgument, "visual_tokens.shape[1]"));
  EXPECT_TRUE(ExpectError(904, "reasoner", ErrorCode::kInvalidArgument, "visual_tokens.shape[1]"));
  // Reasoner: a state token for a checkpoint that declares no state.
  Start(912);
  e = Encoded(912, 0);
  e.state_tokens = testing::MakeTensor(8, 1, static_cast<uint32_t>(cfg_.llm.hidden));
  enc_->Write(e);
  EXPECT_TRUE(ExpectError(912, "reasoner", ErrorCode::kInvalidArgument, "state_tokens.shape[0]"));
  Start(905);
  e = Encoded(905, 0);
  e.visual_tokens.f32()[17] = std::numeric_limits<float>::quiet_NaN();
  enc_->Write(e);
  EXPECT_TRUE(ExpectError(905, "memory", ErrorCode::kNonFinite, "visual_tokens"));
  EXPECT_TRUE(ExpectError(905, "reasoner", ErrorCode::kNonFinite, "visual_tokens"));
  // Truncated payload.
  e = Encoded(905, 0);
  e.instruction_tokens.data.resize(e.instruction_tokens.data.size() - 4);
  enc_->Write(e);
  EXPECT_TRUE(ExpectError(905, "memory", ErrorCode::kInvalidArgument, "instruction_tokens.data"));

  // Action expert and memory: NaN action tokens.
  msg::ActionTokens a = Tokens(905, 0);
  a.action_tokens.f32()[3] = std::numeric_limits<float>::infinity();
  act_->Write(a);
  EXPECT_TRUE(ExpectError(905, "action_expert", ErrorCode::kNonFinite, "action_tokens"));
  EXPECT_TRUE(ExpectError(905, "memory", ErrorCode::kNonFinite, "action_tokens"));
  // Action expert: policy-side memory rows for a weaver checkpoint (memory.consumer weaver).
  a = Tokens(909, 0);  // an episode the memory service never saw: it only reports UNKNOWN_EPISODE
  a.memory_short = testing::MakeTensor(9, 4, static_cast<uint32_t>(cfg_.llm.hidden));
  act_->Write(a);
  EXPECT_TRUE(ExpectError(909, "action_expert", ErrorCode::kInvalidArgument, "memory_short"));

  // Reasoner: mis-shaped memory tokens.
  msg::MemoryTokens m;
  m.episode_id = 906;
  m.step = 0;
  m.memory_short = Tensor::Zeros(DType::kF32, {3, static_cast<uint32_t>(cfg_.llm.hidden)});
  m.memory_long = Tensor::Zeros(DType::kF32, {static_cast<uint32_t>(cfg_.memory.n_long_latents),
                                              static_cast<uint32_t>(cfg_.llm.hidden)});
  memw_->Write(m);
  EXPECT_TRUE(ExpectError(906, "reasoner", ErrorCode::kInvalidArgument, "memory_short"));

  // Memory: an episode that never started.
  enc_->Write(Encoded(907, 0));
  EXPECT_TRUE(ExpectError(907, "memory", ErrorCode::kUnknownEpisode, "never started"));
  act_->Write(Tokens(907, 0));
  EXPECT_TRUE(ExpectError(907, "memory", ErrorCode::kUnknownEpisode, "never started"));

  // Memory: a duplicate read is answered identically; a skipped step is refused after its wait.
  Start(908);
  std::this_thread::sleep_for(200ms);
  enc_->Write(Encoded(908, 0));
  ASSERT_TRUE(mem_.WaitFor([](const msg::MemoryTokens& t) { return t.episode_id == 908 && t.step == 0; }, 10s));
  enc_->Write(Encoded(908, 0));
  ASSERT_TRUE(mem_.WaitCount(2, 10s));
  {
    std::vector<msg::MemoryTokens> replies;
    ASSERT_TRUE(transport::PollUntil(
        [&] {
          replies.clear();
          for (auto& t : mem_.Items()) if (t.episode_id == 908 && t.step == 0) replies.push_back(t);
          return replies.size() >= 2;
        },
        10s));
    EXPECT_TRUE(replies[0] == replies[1]) << "a repeated step must get the same MemoryTokens";
  }
  enc_->Write(Encoded(908, 2));  // step 1 was never written
  EXPECT_TRUE(ExpectError(908, "memory", ErrorCode::kOutOfOrder, "step 2"));

  robot.join();
  // The good episode: complete, identical to the in-process path, no errors.
  std::unique_ptr<robot::InProcessPolicy> ref;
  ASSERT_TRUE(robot::InProcessPolicy::Create(testing::TinyCheckpoint(), &ref).ok());
  robot::EpisodeResult want = robot::RunEpisode(*ref, robot::RobotClientConfig{}, 500, 21, 21, 12);
  ASSERT_TRUE(good.completed) << procs_->Logs();
  ASSERT_EQ(good.steps.size(), want.steps.size());
  for (size_t i = 0; i < want.steps.size(); ++i) {
    EXPECT_TRUE(good.steps[i].chunk.actions == want.steps[i].chunk.actions) << "step " << i;
  }
  EXPECT_TRUE(good.errors.empty());
  // Nothing bad reached a vault: 905 (only bad messages) holds no step; 908
  // holds its valid step 0 (the pipeline answered it) but not the skipped step 2.
  ASSERT_TRUE(vs_.WaitFor([](const msg::VaultState& s) { return s.episode_id == 908 && s.last_step == 0; }, 10s));
  for (const auto& s : vs_.Items()) {
    if (s.episode_id == 908) {
      EXPECT_LE(s.last_step, 0);
    }
    if (s.episode_id == 905) {
      EXPECT_EQ(s.last_step, -1);
    }
  }
  // Every service is still alive.
  for (const char* name : {"encoder", "memory", "reasoner", "action_expert"}) {
    EXPECT_TRUE(procs_->Get(name)->Running()) << name << "\n" << procs_->Logs();
  }
}

}  // namespace
}  // namespace lamem
