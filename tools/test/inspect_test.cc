// lamem-inspect: discovery across every vendor pairing, tensor summaries
// (NaN detection), the vault report on a store written by VaultStore (and
// foreign files refused untouched), trace -> timeline PNG, and the binary
// itself run as a child process (topics, echo, vault, record + timeline).
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>

#include "common/subprocess.h"
#include "common/transport/discovery.h"
#include "common/transport/topics.h"
#include "services/memory/vault.h"
#include "services/memory/vault_store.h"
#include "tests/support/test_domain.h"
#include "tools/lamem_inspect_discovery.h"
#include "tools/lamem_inspect_format.h"
#include "tools/lamem_inspect_timeline.h"
#include "tools/lamem_inspect_vault.h"

namespace lamem::inspect {
namespace {

using namespace std::chrono_literals;
using transport::Vendor;

transport::Options Opts(Vendor v, const std::string& name) {
  transport::Options o;
  o.vendor = v;
  o.domain_id = testing::ClaimTestDomain();
  o.participant_name = name;
  return o;
}

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// --- discovery ---------------------------------------------------------------

struct Pairing {
  Vendor monitor, peer;
};
class DiscoveryPairing : public ::testing::TestWithParam<Pairing> {};

TEST_P(DiscoveryPairing, SeesPeerParticipantAndItsEndpoints) {
  const Pairing p = GetParam();
  const std::string tag = std::string(transport::VendorName(p.monitor)) + "_sees_" + transport::VendorName(p.peer);
  const std::string name = "inspect-test-" + tag;
  const std::string wtopic = "lamem/inspect_test/" + tag + "/hb", rtopic = "lamem/inspect_test/" + tag + "/err";

  auto peer = transport::Participant::Create(Opts(p.peer, name));
  auto w = peer->CreateWriter<msg::Heartbeat>(wtopic, transport::Qos::kState);
  auto r = peer->CreateReader<msg::ServiceError>(rtopic, transport::Qos::kStream, [](msg::ServiceError&&) {});
  auto mon = transport::DiscoveryMonitor::Create(Opts(p.monitor, "inspect-test-monitor"));

  const transport::DiscoveredParticipant* found = nullptr;
  transport::DiscoverySnapshot s;
  bool writer = false, reader = false, self = false;
  const bool ok = transport::PollUntil(
      [&] {
        s = mon->Snapshot();
        found = nullptr;
        self = false;
        for (const auto& x : s.participants) {
          if (x.name == name) found = &x;
          self |= x.self && x.name == "inspect-test-monitor";
        }
        writer = reader = false;
        for (const auto& e : s.endpoints) {
          if (!found || e.participant_prefix != found->guid_prefix) continue;
          writer |= e.is_writer && e.topic == wtopic && e.type == "lamem::wire::Heartbeat" && e.reliable &&
                    e.transient_local;
          reader |= !e.is_writer && e.topic == rtopic && e.type == "lamem::wire::ServiceError" && !e.transient_local;
        }
        return found && writer && reader;
      },
      15s);
  ASSERT_TRUE(ok) << "participant " << (found ? "found" : "missing") << ", writer " << writer << ", reader "
                  << reader << "\n"
                  << FormatGraph(s);
  EXPECT_EQ(found->vendor, transport::VendorName(p.peer));
  EXPECT_EQ(found->guid_prefix.size(), 24u);
  EXPECT_FALSE(found->self);
  EXPECT_TRUE(self) << "the monitor lists itself, marked self";

  // The text views name the topic, its type and the writing participant.
  const std::string topics = FormatTopics(WithoutSelf(s));
  EXPECT_NE(topics.find(wtopic), std::string::npos) << topics;
  EXPECT_NE(topics.find("lamem::wire::Heartbeat"), std::string::npos) << topics;
  EXPECT_NE(topics.find(name), std::string::npos) << topics;
  EXPECT_EQ(FormatParticipants(WithoutSelf(s)).find("inspect-test-monitor"), std::string::npos);

  // A participant that leaves disappears with its endpoints: at once on a
  // clean exit, except Cyclone -> Fast DDS, where Fast DDS 2.9 waits for the
  // Cyclone participant's lease (10 s) to expire.
  r.reset();
  w.reset();
  const std::string prefix = found->guid_prefix;
  peer.reset();
  EXPECT_TRUE(transport::PollUntil(
      [&] {
        for (const auto& x : mon->Snapshot().participants)
          if (x.guid_prefix == prefix) return false;
        return true;
      },
      20s))
      << "participant " << prefix << " still listed after it was deleted";
}

INSTANTIATE_TEST_SUITE_P(AllVendorPairings, DiscoveryPairing,
                         ::testing::Values(Pairing{Vendor::kFastDds, Vendor::kFastDds},
                                           Pairing{Vendor::kFastDds, Vendor::kCyclone},
                                           Pairing{Vendor::kCyclone, Vendor::kFastDds},
                                           Pairing{Vendor::kCyclone, Vendor::kCyclone}),
                         [](const auto& info) {
                           return std::string(transport::VendorName(info.param.monitor)) + "_sees_" +
                                  transport::VendorName(info.param.peer);
                         });

TEST(Discovery, GraphWarnsAboutTypeMismatch) {
  transport::DiscoverySnapshot s;
  s.participants = {{"aa", "one", "cyclone", false}, {"bb", "two", "fastdds", false}};
  s.endpoints.push_back({"aa01", "aa", true, "lamem/x", "lamem::wire::Heartbeat", true, false, {}});
  s.endpoints.push_back({"bb01", "bb", false, "lamem/x", "lamem::wire::VaultState", true, false, {}});
  s.endpoints.push_back({"cc01", "cc", true, "lamem/x", "lamem::wire::Heartbeat", true, false, {}});  // owner unknown
  transport::Normalize(&s);
  EXPECT_EQ(s.endpoints.size(), 2u) << "an endpoint of an unknown participant is dropped";
  EXPECT_NE(FormatGraph(s).find("WARNING: several types"), std::string::npos) << FormatGraph(s);
  EXPECT_NE(FormatTopics(s).find("TYPE MISMATCH"), std::string::npos) << FormatTopics(s);
  const Json j = SnapshotJson(s);
  EXPECT_EQ(j["topics"][0]["writers"][0]["participant"], "one");
  EXPECT_EQ(j["topics"][0]["readers"][0]["participant"], "two");
}

// --- echo formatting -----------------------------------------------------------

TEST(Format, SummarizesFloatTensors) {
  const float v[] = {-1.5f, 0.f, 1.f, 2.f, 4.f, 0.5f};
  EXPECT_EQ(SummarizeTensor(Tensor::F32({2, 3}, v)), "f32[2,3] min=-1.5 max=4 mean=1 finite");
  EXPECT_EQ(SummarizeTensor(Tensor::F32({2, 3}, v).ToDType(DType::kF16)), "f16[2,3] min=-1.5 max=4 mean=1 finite");
  EXPECT_EQ(SummarizeTensor(Tensor::F32({0, 768})), "f32[0,768] empty");
}

TEST(Format, NamesTheFirstNonFiniteElement) {
  const float v[] = {1.f, 2.f, 3.f, 4.f, NAN, INFINITY, 3.f, 3.f};
  const Tensor t = Tensor::F32({2, 4}, v);
  EXPECT_EQ(SummarizeTensor(t), "f32[2,4] min=1 max=4 mean=2.667 NaN/Inf at index 4 (2 non-finite)");
  // Half precision keeps NaN/Inf: still detected after conversion.
  EXPECT_NE(SummarizeTensor(t.ToDType(DType::kBF16)).find("NaN/Inf at index 4"), std::string::npos);
  const float only_inf[] = {-INFINITY};
  EXPECT_EQ(SummarizeTensor(Tensor::F32({1}, only_inf)), "f32[1] NaN/Inf at index 0 (1 non-finite)");

  const Json j = TensorJson(t, false);
  EXPECT_EQ(j["finite"], false);
  EXPECT_EQ(j["first_nonfinite"], 4);
  EXPECT_EQ(j["nonfinite"], 2);
  EXPECT_FALSE(j.contains("data"));
  const Json full = TensorJson(t, true);
  ASSERT_EQ(full["data"].size(), 8u);
  EXPECT_EQ(full["data"][4], "NaN");
  EXPECT_EQ(full["data"][5], "Inf");
  EXPECT_EQ(full["data"][0], 1.0);
}

TEST(Format, ReportsUnreadableTensorsInsteadOfReadingThem) {
  Tensor t = Tensor::F32({4, 4});
  t.data.resize(10);  // fewer bytes than the shape says
  EXPECT_EQ(SummarizeTensor(t), "f32[4,4] UNREADABLE: 10 bytes for 16 elements");
  Tensor u = Tensor::F32({2});
  u.dtype = static_cast<DType>(9);
  EXPECT_EQ(SummarizeTensor(u), "?[2] UNREADABLE: unknown dtype code 9");
  EXPECT_TRUE(TensorJson(u, true).contains("error"));
  Tensor i = Tensor::Zeros(DType::kI32, {3});
  reinterpret_cast<int32_t*>(i.data.data())[1] = -7;
  EXPECT_EQ(SummarizeTensor(i), "i32[3] min=-7 max=0 mean=-2.333 finite");
  reinterpret_cast<int32_t*>(i.data.data())[2] = 2147483647;
  EXPECT_EQ(TensorJson(i, true)["data"][2], 2147483647) << "integers stay exact in --full";
  const float f[] = {0.208f};
  EXPECT_EQ(TensorJson(Tensor::F32({1}, f), false).dump(),
            R"({"dtype":"f32","shape":[1],"min":0.208,"max":0.208,"mean":0.208,"finite":true})");
  EXPECT_EQ(TensorJson(Tensor::F32({1}, f), true)["data"][0].get<float>(), 0.208f) << "floats round-trip";
}

TEST(Format, OneLinePerMessageWithTrace) {
  msg::MemoryTokens m;
  m.episode_id = 3;
  m.step = 7;
  const float v[] = {1.f, NAN};
  m.memory_short = Tensor::F32({1, 2}, v);
  m.memory_long = Tensor::F32({1, 2});
  m.trace.short_unit_ids = {4, 9};
  m.trace.short_scores = {0.5f, 0.25f};
  m.trace.short_vault_size = 6;
  const std::string line = FormatLine(m);
  EXPECT_EQ(line.find('\n'), std::string::npos);
  EXPECT_EQ(line.rfind("MemoryTokens ep=3 step=7 memory_short=f32[1,2] min=1 max=1 mean=1 NaN/Inf at index 1", 0), 0u)
      << line;
  EXPECT_NE(line.find("short_ids=[4,9] short_scores=[0.5,0.25] short_vault=6"), std::string::npos) << line;
  const Json j = ToJson(m, false);
  EXPECT_EQ(j["memory_short"]["finite"], false);
  EXPECT_EQ(j["trace"]["short_unit_ids"][1], 9);

  msg::ServiceError e;
  e.stage = "memory";
  e.code = static_cast<int32_t>(ErrorCode::kNonFinite);
  e.message = "say \"hi\"";
  EXPECT_NE(FormatLine(e).find("code=NON_FINITE(2) message=\"say \\\"hi\\\"\""), std::string::npos) << FormatLine(e);
}

// The robot's state, the state token and the chunk's representation show.
TEST(Format, StateAndRepresentation) {
  msg::Observation o;
  o.episode_id = 2;
  o.state = {0.5f, -0.25f, 0.056f};
  EXPECT_NE(FormatLine(o).find("state=[0.5,-0.25,0.056]"), std::string::npos) << FormatLine(o);
  EXPECT_EQ(ToJson(o, false)["state"][2].get<float>(), 0.056f);
  msg::EncodedObservation e;
  e.state_tokens = Tensor::F32({1, 2});
  EXPECT_NE(FormatLine(e).find("state_tokens=f32[1,2]"), std::string::npos) << FormatLine(e);
  EXPECT_EQ(ToJson(e, false)["state_tokens"]["shape"][0], 1);
  msg::ActionChunk c;
  c.representation = 1;
  EXPECT_NE(FormatLine(c).find("representation=absolute(1)"), std::string::npos) << FormatLine(c);
  EXPECT_EQ(ToJson(c, false)["representation"], "absolute");
  c.representation = 5;
  EXPECT_NE(FormatLine(c).find("representation=unknown(5)"), std::string::npos) << FormatLine(c);
}

TEST(Format, TopicTableAndTypeNames) {
  transport::MsgKind k;
  transport::Qos q;
  ASSERT_TRUE(KindOfTopic(topics::kVaultState.name, &k, &q));
  EXPECT_EQ(k, transport::MsgKind::kVaultState);
  EXPECT_EQ(q, transport::Qos::kState);
  ASSERT_TRUE(KindOfTopic(topics::kMemoryTokens.name, &k, &q));
  EXPECT_EQ(k, transport::MsgKind::kMemoryTokens);
  EXPECT_FALSE(KindOfTopic("lamem/nope", &k, &q));
  ASSERT_TRUE(ParseKind("lamem::wire::ActionChunk", &k));
  EXPECT_EQ(k, transport::MsgKind::kActionChunk);
  ASSERT_TRUE(ParseKind("Heartbeat", &k));
  EXPECT_EQ(k, transport::MsgKind::kHeartbeat);
  EXPECT_FALSE(ParseKind("Nope", &k));
}

// --- vault store -----------------------------------------------------------------

// Short vault: dim 2, keys chosen so norms and cosines are known exactly.
memory::StoredEpisode MakeEpisode(int64_t id) {
  memory::Vault s(4, 1, 2), l(4, 1, 2);
  const float keys[][2] = {{3, 4}, {1, 0}, {0, 1}};  // |k| = 5, 1, 1; cos(k1,k2) = 0.6, cos(k2,k3) = 0
  for (int t = 0; t < 3; ++t) {
    EXPECT_TRUE(s.Append(t, keys[t], keys[t]).ok());
    EXPECT_TRUE(l.AppendMeanKey(t, keys[t]).ok());
  }
  memory::StoredEpisode e;
  e.episode_id = id;
  e.open = id % 2 == 1;
  e.last_written_step = 2;
  e.seed = 5;
  e.instruction = "open the drawer";
  e.short_vault = s.Export();
  e.long_vault = l.Export();
  return e;
}

std::string WriteStore(const std::string& dir) {
  const std::string path = dir + "/vaults.db";
  std::unique_ptr<memory::VaultStore> st;
  EXPECT_TRUE(memory::VaultStore::Open(path, false, &st).ok());
  EXPECT_TRUE(st->SaveEpisode(MakeEpisode(7)).ok());
  EXPECT_TRUE(st->SaveEpisode(MakeEpisode(8)).ok());
  return path;
}

TEST(Vault, ReportsUnitsKeyNormsAndAdjacentCosines) {
  const std::string path = WriteStore(MakeTempDir("lamem-inspect"));
  std::vector<EpisodeReport> eps;
  ASSERT_TRUE(LoadVaultReport(path, nullptr, &eps).ok());
  ASSERT_EQ(eps.size(), 2u);
  EXPECT_EQ(eps[0].episode_id, 7);
  EXPECT_TRUE(eps[0].open);
  EXPECT_FALSE(eps[1].open);
  const VaultRows& v = eps[0].short_vault;
  ASSERT_EQ(v.units.size(), 3u);
  EXPECT_EQ(v.capacity, 4u);
  EXPECT_EQ(v.dim, 2u);
  EXPECT_EQ(v.units[1].first_step, 1);
  EXPECT_EQ(v.units[1].merged_count, 1);
  EXPECT_NEAR(v.units[0].key_norm, 5.0, 1e-9);
  EXPECT_NEAR(v.units[0].next_cosine, 0.6, 1e-7);
  EXPECT_NEAR(v.units[1].next_cosine, 0.0, 1e-9);
  EXPECT_FALSE(v.units[2].has_next);

  const int64_t want = 8;
  ASSERT_TRUE(LoadVaultReport(path, &want, &eps).ok());
  ASSERT_EQ(eps.size(), 1u);
  const std::string text = FormatVaultReport(path, eps, true);
  EXPECT_NE(text.find("episode 8  closed  last step 2"), std::string::npos) << text;
  EXPECT_NE(text.find("short-term vault: 3/4 units"), std::string::npos) << text;
  EXPECT_NE(text.find("5.0000"), std::string::npos) << text;
  const Json j = VaultReportJson(path, eps);
  EXPECT_EQ(j["episodes"][0]["short"]["units"][2]["next_key_cosine"], nullptr);

  const int64_t missing = 99;
  EXPECT_EQ(LoadVaultReport(path, &missing, &eps).code(), ErrorCode::kUnknownEpisode);
}

TEST(Vault, RefusesForeignAndCorruptFilesWithoutTouchingThem) {
  const std::string dir = MakeTempDir("lamem-inspect");
  std::vector<EpisodeReport> eps;
  EXPECT_EQ(LoadVaultReport(dir + "/absent.db", nullptr, &eps).code(), ErrorCode::kNotFound);
  EXPECT_FALSE(std::ifstream(dir + "/absent.db").good()) << "the inspector must not create a store";

  const std::string foreign = dir + "/foreign.db";
  sqlite3* db;
  ASSERT_EQ(sqlite3_open(foreign.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE songs(title TEXT); INSERT INTO songs VALUES('x')", nullptr, nullptr,
                         nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  const std::string before = ReadFile(foreign);
  Status s = LoadVaultReport(foreign, nullptr, &eps);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  EXPECT_NE(s.message().find("not a lamem vault store"), std::string::npos) << s.ToString();
  EXPECT_EQ(ReadFile(foreign), before) << "a foreign database must be left byte-for-byte as it was";

  const std::string garbage = dir + "/garbage.db";
  std::ofstream(garbage) << std::string(4096, 'x');
  s = LoadVaultReport(garbage, nullptr, &eps);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData) << s.ToString();

  std::ofstream(dir + "/empty.db").close();
  EXPECT_EQ(LoadVaultReport(dir + "/empty.db", nullptr, &eps).code(), ErrorCode::kCorruptData);
}

// --- timeline ----------------------------------------------------------------------

// A recorded 12-step episode: step t retrieves the two most recent units.
std::string WriteTrace(const std::string& dir, int64_t episode) {
  const std::string path = dir + "/trace.jsonl";
  std::ofstream f(path);
  f << TraceHeaderJson().dump() << "\n";
  msg::VaultState v;
  v.episode_id = episode;
  for (int t = 0; t < 12; ++t) {
    if (t > 0) {
      msg::MemoryTokens m;
      m.episode_id = episode;
      m.step = t;
      for (int k = std::max(0, t - 2); k < t; ++k) {
        m.trace.short_unit_ids.push_back(k);
        m.trace.short_scores.push_back(0.1f * static_cast<float>(k));
        m.trace.long_unit_ids.push_back(100 + k / 4);
        m.trace.long_scores.push_back(-0.2f);
      }
      f << TraceLineJson(m).dump() << "\n";
    }
    v.last_step = t;
    v.short_units.push_back({t, t, t, 1, 0.f});
    v.long_units.clear();
    for (int g = 0; g <= t / 4; ++g) v.long_units.push_back({100 + g, 4 * g, std::min(t, 4 * g + 3), 4, 0.f});
    f << TraceLineJson(v).dump() << "\n";
  }
  msg::MemoryTokens other;  // another episode in the same file
  other.episode_id = episode + 1;
  other.step = 1;
  f << TraceLineJson(other).dump() << "\n";
  return path;
}

TEST(Timeline, LoadsTraceAndResolvesStepRanges) {
  const std::string path = WriteTrace(MakeTempDir("lamem-inspect"), 42);
  std::vector<int64_t> eps;
  ASSERT_TRUE(ListTraceEpisodes(path, &eps).ok());
  EXPECT_EQ(eps, (std::vector<int64_t>{42, 43}));
  Timeline t;
  ASSERT_TRUE(LoadTimeline(path, 42, &t).ok());
  ASSERT_EQ(t.steps.size(), 11u);
  EXPECT_EQ(t.unresolved, 0);
  EXPECT_EQ(t.max_step, 11);
  EXPECT_FLOAT_EQ(t.min_score, -0.2f);
  EXPECT_FLOAT_EQ(t.max_score, 0.1f * 10);
  const TimelineStep& s9 = t.steps[8];
  ASSERT_EQ(s9.step, 9);
  ASSERT_EQ(s9.long_units.size(), 2u);
  EXPECT_TRUE(s9.long_units[0].resolved);
  EXPECT_EQ(s9.long_units[0].first_step, 4);  // unit 101 covers steps 4-7
  EXPECT_EQ(s9.long_units[0].last_step, 7);

  Status missing = LoadTimeline(path, 5, &t);
  EXPECT_EQ(missing.code(), ErrorCode::kNotFound);
  EXPECT_NE(missing.message().find("episodes present: 42, 43"), std::string::npos) << missing.ToString();
}

TEST(Timeline, RefusesStoresAndMalformedTraces) {
  const std::string dir = MakeTempDir("lamem-inspect");
  Timeline t;
  Status s = LoadTimeline(WriteStore(dir), 7, &t);
  EXPECT_EQ(s.code(), ErrorCode::kInvalidArgument);
  EXPECT_NE(s.message().find("lamem-inspect record"), std::string::npos) << s.ToString();

  const std::string bad = dir + "/bad.jsonl";
  std::ofstream(bad) << TraceHeaderJson().dump() << "\n"
                     << R"({"kind":"tokens","episode_id":1,"step":1,"trace":{}})" << "\n";
  s = LoadTimeline(bad, 1, &t);
  EXPECT_EQ(s.code(), ErrorCode::kCorruptData);
  EXPECT_NE(s.message().find("bad.jsonl:2:"), std::string::npos) << s.ToString();
  std::ofstream(bad) << "{\"kind\":\"tokens\"}\n";
  EXPECT_EQ(LoadTimeline(bad, 1, &t).code(), ErrorCode::kCorruptData) << "no header";
  std::ofstream(bad) << TraceHeaderJson().dump() << "\nnot json\n";
  EXPECT_EQ(LoadTimeline(bad, 1, &t).code(), ErrorCode::kCorruptData);
}

TEST(Timeline, RendersPngOfRequestedSizeWithScoreColours) {
  const std::string dir = MakeTempDir("lamem-inspect");
  Timeline t;
  ASSERT_TRUE(LoadTimeline(WriteTrace(dir, 42), 42, &t).ok());
  cv::Mat img;
  ASSERT_TRUE(RenderTimeline(t, 900, 420, &img).ok());
  const std::string png = dir + "/timeline.png";
  ASSERT_TRUE(cv::imwrite(png, img));
  const cv::Mat back = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  EXPECT_EQ(back.cols, 900);
  EXPECT_EQ(back.rows, 420);
  // Marks are coloured (viridis); axes, grid and text are grey.
  int coloured = 0, non_background = 0;
  for (int y = 0; y < back.rows; ++y)
    for (int x = 0; x < back.cols; ++x) {
      const cv::Vec3b p = back.at<cv::Vec3b>(y, x);
      if (p != cv::Vec3b(255, 255, 255)) ++non_background;
      const int spread = std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]});
      if (spread > 60) ++coloured;
    }
  EXPECT_GT(non_background, 5000);
  EXPECT_GT(coloured, 2000) << "retrieved units should be drawn in colour";

  // An empty timeline still renders (axes only), with no coloured marks
  // outside the legend.
  Timeline empty = t;
  for (auto& st : empty.steps) st.short_units.clear(), st.long_units.clear();
  cv::Mat blank;
  ASSERT_TRUE(RenderTimeline(empty, 900, 420, &blank).ok());
  int blank_coloured = 0;
  for (int y = 0; y < blank.rows; ++y)
    for (int x = 0; x < blank.cols - 80; ++x) {  // the legend is the right-most 80 px
      const cv::Vec3b p = blank.at<cv::Vec3b>(y, x);
      blank_coloured += std::max({p[0], p[1], p[2]}) - std::min({p[0], p[1], p[2]}) > 60;
    }
  EXPECT_EQ(blank_coloured, 0);
  EXPECT_EQ(RenderTimeline(t, 50, 420, &img).code(), ErrorCode::kInvalidArgument);
}

// --- the binary, as a child process -----------------------------------------------

std::vector<std::string> DdsArgs(Vendor v) {
  return {"--vendor", transport::VendorName(v), "--domain", std::to_string(testing::ClaimTestDomain())};
}

std::vector<std::string> Cat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// `lamem-inspect topics` of one vendor lists a writer of the other vendor.
void ExpectTopicsCliSees(Vendor inspector, Vendor peer_vendor) {
  const std::string tag = std::string(transport::VendorName(inspector)) + "_" + transport::VendorName(peer_vendor);
  const std::string topic = "lamem/inspect_cli/" + tag;
  auto peer = transport::Participant::Create(Opts(peer_vendor, "inspect-cli-peer-" + tag));
  auto w = peer->CreateWriter<msg::VaultState>(topic, transport::Qos::kState);
  const std::string dir = MakeTempDir("lamem-inspect");
  ChildProcess child(Cat({"lamem-inspect", "topics"}, Cat(DdsArgs(inspector), {"--wait-ms", "4000"})),
                     dir + "/topics.log");
  ASSERT_EQ(child.Wait(60s), 0) << child.ReadLog();
  const std::string out = child.ReadLog();
  const size_t row = out.find(topic);
  ASSERT_NE(row, std::string::npos) << out;
  const std::string line = out.substr(row, out.find('\n', row) - row);
  EXPECT_NE(line.find("lamem::wire::VaultState"), std::string::npos) << line;
  EXPECT_NE(line.find("inspect-cli-peer-" + tag), std::string::npos) << line;
}

TEST(Cli, TopicsCyclonePeerSeenByFastDdsInspector) { ExpectTopicsCliSees(Vendor::kFastDds, Vendor::kCyclone); }
TEST(Cli, TopicsFastDdsPeerSeenByCycloneInspector) { ExpectTopicsCliSees(Vendor::kCyclone, Vendor::kFastDds); }

TEST(Cli, EchoPrintsTransientLocalStateOfTheOtherVendor) {
  // `echo --count 1` prints whatever sample comes first, so the peer and the
  // echo share a partition of their own: a pipeline that happens to be on this
  // domain (another CI run on a shared loopback) cannot answer in its place.
  const std::string partition = "inspect-echo-" + std::to_string(::getpid());
  transport::Options o = Opts(Vendor::kCyclone, "inspect-echo-peer");
  o.partitions = {partition};
  auto peer = transport::Participant::Create(o);
  auto w = peer->CreateWriter<msg::VaultState>(topics::kVaultState.name, topics::kVaultState.qos);
  msg::VaultState v;
  v.episode_id = 31;
  v.last_step = 4;
  v.open = true;
  v.capacity = 8;
  v.short_units = {{1, 0, 4, 5, 0.9f}};
  ASSERT_TRUE(w->Write(v));
  const std::string dir = MakeTempDir("lamem-inspect");
  ChildProcess child(Cat({"lamem-inspect", "echo", topics::kVaultState.name, "--count", "1", "--timeout-s", "30"},
                         Cat(DdsArgs(Vendor::kFastDds), {"--partition", partition})),
                     dir + "/echo.log");
  ASSERT_EQ(child.Wait(60s), 0) << child.ReadLog();
  EXPECT_NE(child.ReadLog().find("VaultState ep=31 last_step=4 open capacity=8 short=1 units (0 merges) [1:0-4x5]"),
            std::string::npos)
      << child.ReadLog();
}

TEST(Cli, VaultShowsStoreAndRefusesForeignFileWithExitCode) {
  const std::string dir = MakeTempDir("lamem-inspect");
  const std::string store = WriteStore(dir);
  {
    ChildProcess child({"lamem-inspect", "vault", store, "--episode", "7"}, dir + "/vault.log");
    ASSERT_EQ(child.Wait(30s), 0) << child.ReadLog();
    const std::string out = child.ReadLog();
    EXPECT_NE(out.find("episode 7  open  last step 2"), std::string::npos) << out;
    EXPECT_NE(out.find("COS(NEXT)"), std::string::npos) << out;
    EXPECT_NE(out.find("0.6000"), std::string::npos) << out;
  }
  const std::string foreign = dir + "/foreign.db";
  sqlite3* db;
  ASSERT_EQ(sqlite3_open(foreign.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE t(x)", nullptr, nullptr, nullptr), SQLITE_OK);
  sqlite3_close(db);
  ChildProcess child({"lamem-inspect", "vault", foreign}, dir + "/foreign.log");
  EXPECT_EQ(child.Wait(30s), 1) << child.ReadLog();
  EXPECT_NE(child.ReadLog().find("CORRUPT_DATA: vault store: " + foreign + " is not a lamem vault store"),
            std::string::npos)
      << child.ReadLog();
}

TEST(Cli, RecordThenTimelineAcrossVendors) {
  const std::string dir = MakeTempDir("lamem-inspect");
  const std::string trace = dir + "/trace.jsonl", png = dir + "/timeline.png";
  ChildProcess rec(Cat({"lamem-inspect", "record", "--out", trace, "--episode", "5", "--count", "6", "--timeout-s",
                        "60"},
                       DdsArgs(Vendor::kFastDds)),
                   dir + "/record.log");
  ASSERT_TRUE(rec.WaitForLine("recording", 30s)) << rec.ReadLog();

  auto peer = transport::Participant::Create(Opts(Vendor::kCyclone, "inspect-record-peer"));
  auto vw = peer->CreateWriter<msg::VaultState>(topics::kVaultState.name, topics::kVaultState.qos);
  auto tw = peer->CreateWriter<msg::MemoryTokens>(topics::kMemoryTokens.name, topics::kMemoryTokens.qos);
  ASSERT_TRUE(tw->WaitForReaders(1, 30s));
  msg::VaultState v;
  v.episode_id = 5;
  for (int t = 0; t < 4; ++t) v.short_units.push_back({10 + t, t, t, 1, 0.f});
  v.long_units = {{20, 0, 3, 4, 0.f}};
  v.last_step = 3;
  ASSERT_TRUE(vw->Write(v));
  // Volatile samples right after matching can be lost (docs/ARCHITECTURE.md):
  // re-send steps until the recorder has its count; a re-sent step replaces
  // the earlier one in the timeline.
  for (int round = 0; round < 200 && rec.Running(); ++round) {
    for (int t = 1; t <= 4; ++t) {
      msg::MemoryTokens m;
      m.episode_id = round % 2 ? 5 : 6;  // episode 6 is filtered out by --episode 5
      m.step = t;
      m.memory_short = Tensor::F32({1, 4});
      m.memory_long = Tensor::F32({1, 4});
      m.trace.short_unit_ids = {10 + t - 1};
      m.trace.short_scores = {0.25f * t};
      m.trace.long_unit_ids = {20};
      m.trace.long_scores = {0.1f};
      tw->Write(m);
    }
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(rec.Wait(30s), 0) << rec.ReadLog();

  std::vector<int64_t> eps;
  ASSERT_TRUE(ListTraceEpisodes(trace, &eps).ok()) << ReadFile(trace);
  EXPECT_EQ(eps, std::vector<int64_t>{5});
  ChildProcess tl({"lamem-inspect", "timeline", trace, "--episode", "5", "--out", png, "--width", "640", "--height",
                   "360"},
                  dir + "/timeline.log");
  ASSERT_EQ(tl.Wait(30s), 0) << tl.ReadLog();
  EXPECT_NE(tl.ReadLog().find("episode 5:"), std::string::npos) << tl.ReadLog();
  const cv::Mat img = cv::imread(png, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 360);
}

}  // namespace
}  // namespace lamem::inspect
