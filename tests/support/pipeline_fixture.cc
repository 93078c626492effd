#include "tests/support/pipeline_fixture.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "common/nn/safetensors.h"

namespace lamem::testing {

std::string TinyCheckpoint() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src && *src ? src : ".") + "/checkpoints/tiny-untrained";
}

Status MakeConsumerCheckpoint(MemoryConsumer mode, const std::string& dst_dir) {
  namespace fs = std::filesystem;
  const std::string src = TinyCheckpoint();
  ModelConfig c;
  LAMEM_RETURN_IF_ERROR(LoadConfig(src + "/config.json", &c));
  c.memory.consumer = mode;
  c.name += std::string("-") + MemoryConsumerName(mode);
  std::unique_ptr<weights::SafeTensors> st;
  LAMEM_RETURN_IF_ERROR(weights::SafeTensors::Open(src + "/model.safetensors", &st));
  std::vector<weights::NamedTensor> ts;
  for (const auto& n : st->Names()) {
    if (c.RawMemory() && n.rfind("condenser.", 0) == 0) continue;
    const auto* e = st->Find(n);
    weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
    LAMEM_RETURN_IF_ERROR(st->ReadF32(n, e->shape, t.values.data()));
    ts.push_back(std::move(t));
  }
  const int C = c.llm.hidden, H = c.action_expert.hidden;
  std::mt19937_64 g(static_cast<uint64_t>(mode) * 7919 + 17);
  std::normal_distribution<float> n01(0.f, 1.f);
  auto gauss = [&](std::vector<int64_t> shape, float scale) {
    size_t k = 1;
    for (int64_t d : shape) k *= static_cast<size_t>(d);
    std::vector<float> v(k);
    for (auto& x : v) x = scale * n01(g);
    return v;
  };
  if (!c.WeavesMemory()) {
    ts.push_back({"policy_memory.embed.weight", {H, C}, gauss({H, C}, 1.f / std::sqrt(static_cast<float>(C)))});
    ts.push_back({"policy_memory.embed.bias", {H}, gauss({H}, 0.02f)});
    ts.push_back({"policy_memory.pos", {c.PolicyMemorySlots(), H}, gauss({c.PolicyMemorySlots(), H}, 0.5f)});
  }
  std::error_code ec;
  fs::create_directories(dst_dir, ec);
  LAMEM_RETURN_IF_ERROR(weights::WriteSafeTensors(dst_dir + "/model.safetensors", ts, weights::StDType::kF16));
  std::ofstream(dst_dir + "/config.json") << ConfigToJson(c) << "\n";
  for (const char* f : {"tokenizer.model", "dataset_statistics.json"}) {
    fs::remove(dst_dir + "/" + f, ec);
    fs::create_symlink(fs::absolute(src + "/" + f), dst_dir + "/" + f, ec);
    if (ec) return {ErrorCode::kInternal, dst_dir + "/" + f + ": " + ec.message()};
  }
  return Status::Ok();
}

Status MakeStateCheckpoint(bool absolute, const std::string& dst_dir) {
  namespace fs = std::filesystem;
  const std::string src = TinyCheckpoint();
  ModelConfig c;
  LAMEM_RETURN_IF_ERROR(LoadConfig(src + "/config.json", &c));
  c.name += "-state";
  c.state.names = {"ee_x", "ee_y", "ee_z", "gripper_width"};
  c.state.units = {"m", "m", "m", "m"};
  if (absolute) {
    c.action_space.representation = ActionRepresentation::kAbsolute;
    c.action_space.names = {"x", "y", "z", "roll", "pitch", "yaw", "gripper"};
  }
  LAMEM_RETURN_IF_ERROR(ValidateConfig(c));
  std::unique_ptr<weights::SafeTensors> st;
  LAMEM_RETURN_IF_ERROR(weights::SafeTensors::Open(src + "/model.safetensors", &st));
  std::vector<weights::NamedTensor> ts;
  for (const auto& n : st->Names()) {
    const auto* e = st->Find(n);
    weights::NamedTensor t{n, e->shape, std::vector<float>(e->NumElements())};
    LAMEM_RETURN_IF_ERROR(st->ReadF32(n, e->shape, t.values.data()));
    ts.push_back(std::move(t));
  }
  const int C = c.llm.hidden, S = c.StateDim();
  std::mt19937_64 g(4242);
  std::normal_distribution<float> n01(0.f, 1.f);
  std::vector<float> w(static_cast<size_t>(C) * S), b(static_cast<size_t>(C));
  for (auto& x : w) x = n01(g) / std::sqrt(static_cast<float>(S));
  for (auto& x : b) x = 0.02f * n01(g);
  ts.push_back({"state_projector.weight", {C, S}, std::move(w)});
  ts.push_back({"state_projector.bias", {C}, std::move(b)});
  std::error_code ec;
  fs::create_directories(dst_dir, ec);
  LAMEM_RETURN_IF_ERROR(weights::WriteSafeTensors(dst_dir + "/model.safetensors", ts, weights::StDType::kF16));
  std::ofstream(dst_dir + "/config.json") << ConfigToJson(c) << "\n";
  std::ifstream in(src + "/dataset_statistics.json");
  auto stats = nlohmann::json::parse(in, nullptr, false);
  if (stats.is_discarded() || !stats.is_object() || stats.size() != 1)
    return {ErrorCode::kCorruptData, src + "/dataset_statistics.json: not one dataset"};
  // The synthetic scene's workspace: |x|, |y| <= 0.3, z in [0, 0.4], widths 0.024-0.056.
  stats.begin().value()["state"] = {{"mean", {0.0, 0.0, 0.15, 0.05}}, {"std", {0.15, 0.15, 0.1, 0.015}}};
  std::ofstream(dst_dir + "/dataset_statistics.json") << stats.dump(2) << "\n";
  fs::remove(dst_dir + "/tokenizer.model", ec);
  fs::create_symlink(fs::absolute(src + "/tokenizer.model"), dst_dir + "/tokenizer.model", ec);
  if (ec) return {ErrorCode::kInternal, dst_dir + "/tokenizer.model: " + ec.message()};
  return Status::Ok();
}

PipelineProcesses::PipelineProcesses(uint32_t domain, std::string checkpoint, std::string dir)
    : domain_(domain), checkpoint_(std::move(checkpoint)), dir_(std::move(dir)) {}

RunningPipeline::RunningPipeline(uint32_t domain, const std::string& checkpoint, const std::string& dir,
                                 const std::vector<ServiceSpec>& services, const std::string& client_vendor,
                                 const robot::RobotClientConfig& config, std::chrono::seconds wait)
    : procs_(domain, checkpoint, dir) {
  procs_.Start(services);
  transport::Options o;
  o.vendor = transport::ParseVendor(client_vendor);
  o.domain_id = domain;
  participant_ = transport::Participant::Create(o);
  client_ = std::make_unique<robot::RobotClient>(*participant_, config);
  ready_ = client_->WaitForPipeline(wait);
}

PipelineProcesses::~PipelineProcesses() {
  for (auto& [name, p] : procs_) p->Signal(15);
  for (auto& [name, p] : procs_) p->Wait(std::chrono::seconds(10));
}

std::vector<ServiceSpec> PipelineProcesses::AllOn(const std::string& vendor) {
  return {{"encoder", vendor, {}}, {"memory", vendor, {}}, {"reasoner", vendor, {}}, {"action_expert", vendor, {}}};
}

void PipelineProcesses::Start(const std::vector<ServiceSpec>& services) {
  for (const auto& s : services) Start(s);
}

void PipelineProcesses::Start(const ServiceSpec& s) {
  specs_[s.name] = s;
  // "memory:1", "encoder:2": a second instance of the same service.
  const std::string base = s.name.substr(0, s.name.find(':'));
  std::string exe = base == "action_expert" ? "lamem-action-expert" : "lamem-" + base;
  std::vector<std::string> argv = {exe, "--checkpoint", checkpoint_, "--vendor", s.vendor, "--domain",
                                   std::to_string(domain_)};
  const bool own_data_dir = std::find(s.extra_args.begin(), s.extra_args.end(), "--data-dir") != s.extra_args.end();
  if (exe == "lamem-memory" && !own_data_dir) {  // a replica may name its own
    argv.push_back("--data-dir");
    argv.push_back(dir_ + "/memory-data");
  }
  argv.insert(argv.end(), s.extra_args.begin(), s.extra_args.end());
  int n = ++starts_[s.name];
  // Four OpenMP processes share two cores: spinning idle threads would steal
  // the cores the busy stage needs.
  procs_[s.name] = std::make_unique<ChildProcess>(argv, dir_ + "/" + s.name + "." + std::to_string(n) + ".log",
                                                  std::vector<std::string>{"OMP_WAIT_POLICY=passive"});
}

void PipelineProcesses::Kill9(const std::string& name) { procs_.at(name)->Kill9(); }

void PipelineProcesses::Stop(const std::string& name) {
  procs_.at(name)->Signal(15);
  procs_.at(name)->Wait(std::chrono::seconds(10));
}

std::string PipelineProcesses::Logs() const {
  std::string all;
  for (const auto& [name, p] : procs_) {
    std::string log = p->ReadLog();
    if (log.size() > 4000) log = "..." + log.substr(log.size() - 4000);
    all += "---- " + name + " (" + p->log_path() + ")\n" + log;
  }
  return all;
}

}  // namespace lamem::testing
