// Config schema: the committed configs parse, bad fields are named (the
// optional state and action_space sections too), and the paper-size
// parameter count is computed without allocating the model.
#include <gtest/gtest.h>

#include <cstdlib>

#include "common/model/config.h"
#include "common/nn/safetensors.h"

namespace lamem {
namespace {

std::string ConfigPath(const std::string& name) {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src ? src : ".") + "/configs/" + name + ".json";
}

TEST(Config, CommittedConfigsParse) {
  for (const char* n : {"tiny", "base", "paper"}) {
    ModelConfig c;
    Status s = LoadConfig(ConfigPath(n), &c);
    ASSERT_TRUE(s.ok()) << s.ToString();
    EXPECT_EQ(c.name, n);
    // Round trip through JSON.
    ModelConfig c2;
    ASSERT_TRUE(ParseConfig(ConfigToJson(c), &c2).ok());
    EXPECT_EQ(ConfigToJson(c2), ConfigToJson(c));
  }
  ModelConfig t;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &t).ok());
  EXPECT_EQ(t.NumPatches(), 64);
  EXPECT_EQ(t.VisionFeatureDim(), 256);
  EXPECT_EQ(t.NumMemoryTokens(), 12);
  EXPECT_EQ(t.SequenceLength(20), 20 + 12 + 64 + 4);
}

// The start-up line: the note's first sentence, pointers into training/ dropped.
TEST(Config, SummaryIsOneLineWithoutLabPointers) {
  ModelConfig c;
  c.note = "TRAINED per-frame policy (training/recipes/x.sh): state token (4 values). Round 2 of DAgger.\nmore";
  EXPECT_EQ(c.Summary(), "TRAINED per-frame policy: state token (4 values).");
  c.note = "UNTRAINED: seeded random init (seed 0); actions are meaningless";
  EXPECT_EQ(c.Summary(), c.note);
  c.note = "";
  EXPECT_EQ(c.Summary(), "");
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  ASSERT_TRUE(LoadConfig(std::string(src ? src : ".") + "/checkpoints/tiny-tabletop/config.json", &c).ok());
  EXPECT_EQ(c.Summary().find("training/"), std::string::npos) << c.Summary();
  EXPECT_EQ(c.Summary().rfind("TRAINED", 0), 0u) << c.Summary();
}

TEST(Config, BadFieldsAreNamed) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  std::string good = ConfigToJson(c);
  auto expect_bad = [&](const std::string& from, const std::string& to, const std::string& field) {
    std::string s = good;
    size_t p = s.find(from);
    ASSERT_NE(p, std::string::npos) << from;
    s.replace(p, from.size(), to);
    ModelConfig out;
    Status st = ParseConfig(s, &out);
    EXPECT_FALSE(st.ok()) << to;
    EXPECT_NE(st.message().find(field), std::string::npos) << st.message();
  };
  expect_bad("\"heads\": 4,\n    \"hidden\": 256", "\"heads\": 3,\n    \"hidden\": 256", "llm.hidden");
  expect_bad("\"image_size\": 112", "\"image_size\": 113", "image_size");
  expect_bad("\"vocab\": 1000", "\"vocab\": \"x\"", "llm.vocab");
  expect_bad("\"inference_steps\": 10", "\"inference_steps\": 7", "inference_steps");
  expect_bad("\"ffn\": 704", "\"ffn\": 99999999999", "llm.ffn");
  expect_bad("\"image_size\": 112", "\"image_size\": 1000006", "image_size");
  ModelConfig out;
  EXPECT_FALSE(ParseConfig("not json", &out).ok());
  EXPECT_FALSE(ParseConfig("{}", &out).ok());
  EXPECT_EQ(LoadConfig("/nonexistent/config.json", &out).code(), ErrorCode::kNotFound);
}

TEST(Config, MemoryConsumer) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  EXPECT_EQ(c.memory.consumer, MemoryConsumer::kWeaver);  // absent: the weaver
  EXPECT_FALSE(c.MemoryToActionExpert());
  EXPECT_EQ(c.PolicyMemorySlots(), 0);
  std::string j = ConfigToJson(c);
  EXPECT_NE(j.find("\"consumer\": \"weaver\""), std::string::npos);
  const std::pair<const char*, MemoryConsumer> modes[] = {{"policy_side", MemoryConsumer::kPolicySide},
                                                           {"raw_retrieval", MemoryConsumer::kRawRetrieval}};
  for (const auto& [name, mode] : modes) {
    std::string s = j;
    s.replace(s.find("\"weaver\""), 8, std::string("\"") + name + "\"");
    ModelConfig a;
    Status st = ParseConfig(s, &a);
    ASSERT_TRUE(st.ok()) << st.ToString();
    EXPECT_EQ(a.memory.consumer, mode);
    EXPECT_EQ(ConfigToJson(a), s);  // round trip
    EXPECT_EQ(a.NumMemoryTokens(), 0);  // S_t holds no memory tokens
    EXPECT_EQ(a.SequenceLength(20), 20 + 64 + 4);
    EXPECT_TRUE(a.MemoryToActionExpert());
  }
  // Slots per training/lamem_ref/ablations.py n_slots (tiny: L_s 8, L_l 4, K 4, N_s 4, N_a 4).
  c.memory.consumer = MemoryConsumer::kPolicySide;
  EXPECT_EQ(c.PolicyMemorySlots(), 12);
  EXPECT_EQ(c.PolicyMemoryShortRows().max, 8);
  EXPECT_FALSE(c.PolicyMemoryShortRows().Accepts(4));
  c.memory.consumer = MemoryConsumer::kRawRetrieval;
  EXPECT_EQ(c.PolicyMemorySlots(), 4 * (4 + 4));
  EXPECT_TRUE(c.PolicyMemoryLongRows().Accepts(8));
  EXPECT_FALSE(c.PolicyMemoryLongRows().Accepts(6));
  EXPECT_FALSE(c.PolicyMemoryLongRows().Accepts(20));
  c.memory.use_long = false;
  EXPECT_EQ(c.PolicyMemorySlots(), 16);
  c.memory.use_long = true;
  // weaver_raw: the retrieved units woven into S_t (k of N_s / N_a rows each), nothing to the DiT.
  std::string raw = j;
  raw.replace(raw.find("\"weaver\""), 8, "\"weaver_raw\"");
  ModelConfig w;
  ASSERT_TRUE(ParseConfig(raw, &w).ok());
  EXPECT_EQ(w.memory.consumer, MemoryConsumer::kWeaverRaw);
  EXPECT_EQ(ConfigToJson(w), raw);
  EXPECT_TRUE(w.WeavesMemory());
  EXPECT_TRUE(w.RawMemory());
  EXPECT_FALSE(w.MemoryToActionExpert());
  EXPECT_EQ(w.PolicyMemorySlots(), 0);
  EXPECT_EQ(w.NumMemoryTokens(), 4 * 4 + 4 * 4);
  EXPECT_EQ(w.SequenceLength(20), 20 + 32 + 64 + 4);
  EXPECT_TRUE(w.MemoryShortRows().Accepts(0));
  EXPECT_TRUE(w.MemoryShortRows().Accepts(12));
  EXPECT_FALSE(w.MemoryShortRows().Accepts(6));
  EXPECT_FALSE(w.MemoryShortRows().Accepts(20));
  EXPECT_EQ(w.PolicyMemoryShortRows().max, 0);
  ModelConfig woven;
  ASSERT_TRUE(ParseConfig(j, &woven).ok());
  EXPECT_LT(ParameterCount(w).memory, ParameterCount(woven).memory);  // no condensers
  EXPECT_EQ(ParameterCount(w).policy_memory, 0);
  // Unknown values are refused, naming the field.
  std::string bad = j;
  bad.replace(bad.find("\"weaver\""), 8, "\"vlm\"");
  ModelConfig out;
  Status st = ParseConfig(bad, &out);
  EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(st.message().find("memory.consumer"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("vlm"), std::string::npos) << st.message();
  bad = j;
  bad.replace(bad.find("\"weaver\""), 8, "3");
  EXPECT_FALSE(ParseConfig(bad, &out).ok());
}

TEST(Config, MemoryTimeCode) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  EXPECT_EQ(c.memory.time_code, 0.f);  // absent: off, and not written back
  const std::string j = ConfigToJson(c);
  EXPECT_EQ(j.find("time_code"), std::string::npos);
  std::string s = j;
  s.replace(s.find("\"consumer\""), 0, "\"time_code\": 0.5, ");
  ModelConfig a;
  Status st = ParseConfig(s, &a);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(a.memory.time_code, 0.5f);
  ModelConfig b;
  ASSERT_TRUE(ParseConfig(ConfigToJson(a), &b).ok());  // round trip
  EXPECT_EQ(b.memory.time_code, 0.5f);
  for (const char* v : {"-1", "\"on\""}) {
    std::string bad = j;
    bad.replace(bad.find("\"consumer\""), 0, std::string("\"time_code\": ") + v + ", ");
    ModelConfig out;
    st = ParseConfig(bad, &out);
    EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument) << v;
    EXPECT_NE(st.message().find("memory.time_code"), std::string::npos) << st.message();
  }
}

TEST(Config, MemoryCuratorResidual) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  EXPECT_FALSE(c.memory.curator_residual);  // absent: the plain SE bottleneck, and not written back
  const std::string j = ConfigToJson(c);
  EXPECT_EQ(j.find("curator_residual"), std::string::npos);
  std::string s = j;
  s.replace(s.find("\"consumer\""), 0, "\"curator_residual\": true, ");
  ModelConfig a, b;
  ASSERT_TRUE(ParseConfig(s, &a).ok());
  EXPECT_TRUE(a.memory.curator_residual);
  ASSERT_TRUE(ParseConfig(ConfigToJson(a), &b).ok());  // round trip
  EXPECT_TRUE(b.memory.curator_residual);
  s = j;
  s.replace(s.find("\"consumer\""), 0, "\"curator_residual\": 2, ");
  const Status st = ParseConfig(s, &a);
  EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(st.message().find("memory.curator_residual"), std::string::npos) << st.message();
}

// "state": the proprioceptive vector the checkpoint reads (absent: S = 0).
TEST(Config, State) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  EXPECT_EQ(c.StateDim(), 0);  // absent: no state token, and not written back
  EXPECT_EQ(c.NumStateTokens(), 0);
  const std::string j = ConfigToJson(c);
  EXPECT_EQ(j.find("\"state\""), std::string::npos);
  EXPECT_EQ(c.SequenceLength(20), 20 + 12 + 64 + 4);
  auto with = [&](const std::string& section) {
    std::string s = j;
    s.replace(s.find("\"image_size\""), 0, "\"state\": " + section + ", ");
    return s;
  };
  ModelConfig a;
  Status st = ParseConfig(with(R"({"names": ["ee_x", "ee_y", "ee_z", "gripper_width"], "units": ["m", "m", "m", "m"]})"), &a);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(a.StateDim(), 4);
  EXPECT_EQ(a.NumStateTokens(), 1);
  EXPECT_EQ(a.state.names[3], "gripper_width");
  EXPECT_EQ(a.state.units[0], "m");
  EXPECT_EQ(a.SequenceLength(20), 20 + 12 + 64 + 1 + 4);  // s_t is one more token of S_t
  EXPECT_EQ(ParameterCount(a).state_projector, 256 * 4 + 256);
  EXPECT_EQ(ParameterCount(a).total, ParameterCount(c).total + 256 * 4 + 256);
  ModelConfig b;
  ASSERT_TRUE(ParseConfig(ConfigToJson(a), &b).ok());  // round trip
  EXPECT_EQ(b.state.names, a.state.names);
  EXPECT_EQ(b.state.units, a.state.units);
  // Empty section: S = 0, as if absent.
  ASSERT_TRUE(ParseConfig(with("{}"), &b).ok());
  EXPECT_EQ(b.StateDim(), 0);
  ASSERT_TRUE(ParseConfig(with(R"({"names": [], "units": []})"), &b).ok());
  EXPECT_EQ(b.StateDim(), 0);
  // Bad sections are refused, naming the field.
  std::string many_names, many_units;
  for (int i = 0; i < 33; ++i) {
    many_names += std::string(i ? ", " : "") + "\"q" + std::to_string(i) + "\"";
    many_units += std::string(i ? ", " : "") + "\"rad\"";
  }
  const std::pair<std::string, std::string> bad[] = {
      {R"({"names": ["ee_x", "ee_y"], "units": ["m"]})", "state.units"},
      {R"({"names": ["ee_x"]})", "state.units"},
      {R"({"names": ["ee_x", ""], "units": ["m", "m"]})", "state.names[1]"},
      {R"({"names": ["ee_x", "ee_x"], "units": ["m", "m"]})", "state.names[1]"},
      {R"({"names": ["ee_x", 3], "units": ["m", "m"]})", "state.names"},
      {R"({"names": "ee_x", "units": "m"})", "state.names"},
      {R"(["ee_x"])", "state"},
      {"{\"names\": [" + many_names + "], \"units\": [" + many_units + "]}", "at most 32"},
  };
  for (const auto& [section, field] : bad) {
    ModelConfig out;
    st = ParseConfig(with(section), &out);
    EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument) << section;
    EXPECT_NE(st.message().find(field), std::string::npos) << section << ": " << st.message();
  }
  // 32 is the bound itself.
  std::string names32 = many_names.substr(0, many_names.rfind(", ")), units32 = many_units.substr(0, many_units.rfind(", "));
  ASSERT_TRUE(ParseConfig(with("{\"names\": [" + names32 + "], \"units\": [" + units32 + "]}"), &b).ok());
  EXPECT_EQ(b.StateDim(), 32);
}

// "action_space": what an action row means (absent: the delta defaults).
TEST(Config, ActionSpace) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("tiny"), &c).ok());
  EXPECT_EQ(c.action_space.representation, ActionRepresentation::kDelta);
  EXPECT_EQ(c.action_space.names,
            (std::vector<std::string>{"dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"}));
  EXPECT_EQ(c.action_space.units, (std::vector<std::string>{"m", "m", "m", "rad", "rad", "rad", "open"}));
  const std::string j = ConfigToJson(c);
  EXPECT_EQ(j.find("action_space"), std::string::npos);  // the default is not written back
  auto with = [&](const std::string& section) {
    std::string s = j;
    s.replace(s.find("\"image_size\""), 0, "\"action_space\": " + section + ", ");
    return s;
  };
  const std::string absolute =
      R"({"representation": "absolute", "names": ["x", "y", "z", "roll", "pitch", "yaw", "gripper"],)"
      R"( "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})";
  ModelConfig a;
  Status st = ParseConfig(with(absolute), &a);
  ASSERT_TRUE(st.ok()) << st.ToString();
  EXPECT_EQ(a.action_space.representation, ActionRepresentation::kAbsolute);
  EXPECT_EQ(a.action_space.names[0], "x");
  EXPECT_EQ(a.SequenceLength(20), c.SequenceLength(20));  // no token of its own
  ModelConfig b;
  ASSERT_TRUE(ParseConfig(ConfigToJson(a), &b).ok());  // round trip
  EXPECT_EQ(b.action_space.representation, ActionRepresentation::kAbsolute);
  EXPECT_EQ(b.action_space.names, a.action_space.names);
  EXPECT_NE(ConfigToJson(a).find("\"representation\": \"absolute\""), std::string::npos);
  // An explicit delta section with the default names reads as the default.
  ASSERT_TRUE(ParseConfig(with(R"({"representation": "delta", "names": ["dx", "dy", "dz", "droll", "dpitch", "dyaw", "gripper"],)"
                               R"( "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})"),
                          &b).ok());
  EXPECT_TRUE(b.action_space.IsDefault());
  const std::pair<std::string, std::string> bad[] = {
      {R"({"representation": "relative", "names": ["x", "y", "z", "roll", "pitch", "yaw", "gripper"], "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})",
       "action_space.representation"},
      {R"({"names": ["x", "y", "z", "roll", "pitch", "yaw", "gripper"], "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})",
       "action_space.representation"},
      {R"({"representation": "absolute", "names": ["x", "y", "z", "roll", "pitch", "yaw"], "units": ["m", "m", "m", "rad", "rad", "rad"]})",
       "action_expert.action_dim"},
      {R"({"representation": "absolute", "names": ["x", "y", "z", "roll", "pitch", "yaw", "gripper"], "units": ["m"]})",
       "action_space.units"},
      {R"({"representation": "absolute", "names": ["x", "y", "z", "roll", "pitch", "yaw", "x"], "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})",
       "action_space.names[6]"},
      {R"({"representation": "absolute", "units": ["m", "m", "m", "rad", "rad", "rad", "open"]})", "action_space.names"},
      {R"("absolute")", "action_space"},
  };
  for (const auto& [section, field] : bad) {
    ModelConfig out;
    st = ParseConfig(with(section), &out);
    EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument) << section;
    EXPECT_NE(st.message().find(field), std::string::npos) << section << ": " << st.message();
  }
  // ValidateConfig holds the same rules for configs built in code; the
  // defaults name 7 dimensions, so another action_dim must declare its own.
  ModelConfig d = c;
  d.action_expert.action_dim = 6;
  st = ValidateConfig(d);
  EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(st.message().find("action_space is absent"), std::string::npos) << st.message();
  a.action_expert.action_dim = 6;
  a.action_space.names.pop_back();
  a.action_space.units.pop_back();
  st = ValidateConfig(a);
  EXPECT_EQ(st.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(st.message().find("absolute"), std::string::npos) << st.message();
}

TEST(Config, PaperParameterCount) {
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(ConfigPath("paper"), &c).ok());
  ParameterBreakdown p = ParameterCount(c);
  // Llama-2-7B without lm_head: 6,738,415,616 - 32000*4096.
  EXPECT_EQ(p.llm, 6738415616LL - 32000LL * 4096);
  // DINOv2-L/14 (~304M) + SigLIP-so400m trunk (~413M without its pooling head).
  EXPECT_GT(p.vision, 700'000'000LL);
  EXPECT_LT(p.vision, 730'000'000LL);
  // "a diffusion action expert with approximately 300M parameters" (Sec. 4.1).
  EXPECT_GT(p.action_expert, 290'000'000LL);
  EXPECT_LT(p.action_expert, 320'000'000LL);
  // "a 7B-parameter Prismatic VLM backbone" (vision + projector + LLM).
  EXPECT_GT(p.vision + p.projector + p.llm, 7'300'000'000LL);
  EXPECT_LT(p.vision + p.projector + p.llm, 7'500'000'000LL);
  // Three 2-block memory transformers at C=4096 are ~1.2B on their own.
  EXPECT_GT(p.memory, 1'000'000'000LL);
  EXPECT_EQ(p.total, p.vision + p.projector + p.llm + p.weaver + p.memory + p.action_expert);
  EXPECT_EQ(p.state_projector, 0);  // no state section
}

TEST(Config, ParameterCountMatchesReferenceCheckpoint) {
  // The untrained tiny checkpoint is the PyTorch reference's full state_dict
  // (training/fixtures/make_untrained_checkpoint.py): its numel must equal the count.
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  const std::string dir = std::string(src ? src : ".") + "/checkpoints/tiny-untrained";
  ModelConfig c;
  ASSERT_TRUE(LoadConfig(dir + "/config.json", &c).ok());
  std::unique_ptr<weights::SafeTensors> st;
  Status s = weights::SafeTensors::Open(dir + "/model.safetensors", &st);
  ASSERT_TRUE(s.ok()) << s.ToString();
  long long by_prefix[7] = {0};
  const char* prefixes[7] = {"vision.", "projector.", "llm.", "weaver.", "action_expert.", "curator.", ""};
  long long total = 0;
  for (const auto& n : st->Names()) {
    const long long k = static_cast<long long>(st->Find(n)->NumElements());
    total += k;
    for (int i = 0; i < 6; ++i)
      if (n.rfind(prefixes[i], 0) == 0) by_prefix[i] += k;
  }
  ParameterBreakdown p = ParameterCount(c);
  EXPECT_EQ(p.vision, by_prefix[0]);
  EXPECT_EQ(p.projector, by_prefix[1]);
  EXPECT_EQ(p.llm, by_prefix[2]);
  EXPECT_EQ(p.weaver, by_prefix[3]);
  EXPECT_EQ(p.action_expert, by_prefix[4]);
  EXPECT_EQ(p.total, total);
}

}  // namespace
}  // namespace lamem
