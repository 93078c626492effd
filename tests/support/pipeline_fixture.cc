#include "tests/support/pipeline_fixture.h"

#include <cstdlib>
#include <stdexcept>

namespace lamem::testing {

std::string TinyCheckpoint() {
  const char* src = std::getenv("LAMEM_SOURCE_DIR");
  return std::string(src && *src ? src : ".") + "/checkpoints/tiny-untrained";
}

PipelineProcesses::PipelineProcesses(uint32_t domain, std::string checkpoint, std::string dir)
    : domain_(domain), checkpoint_(std::move(checkpoint)), dir_(std::move(dir)) {}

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
  if (exe == "lamem-memory") {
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
