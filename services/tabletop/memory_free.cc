#include "services/tabletop/memory_free.h"

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

namespace lamem::tabletop {

Status MakeMemoryFreeCheckpoint(const std::string& src_dir, const std::string& dst_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path src = fs::absolute(src_dir, ec), dst = dst_dir;
  std::ifstream in(src / "config.json");
  if (!in) return {ErrorCode::kNotFound, (src / "config.json").string() + ": cannot read"};
  auto cfg = nlohmann::json::parse(in, nullptr, false);
  if (cfg.is_discarded() || !cfg.contains("memory")) {
    return {ErrorCode::kCorruptData, (src / "config.json").string() + ": not JSON with a \"memory\" section"};
  }
  cfg["memory"]["use_short"] = false;
  cfg["memory"]["use_long"] = false;
  cfg["name"] = cfg.value("name", std::string("checkpoint")) + "-no-memory";
  fs::create_directories(dst, ec);
  if (ec) return {ErrorCode::kInternal, dst.string() + ": " + ec.message()};
  for (const auto& entry : fs::directory_iterator(src)) {
    if (entry.path().filename() == "config.json") continue;
    fs::path link = dst / entry.path().filename();
    fs::remove(link, ec);
    fs::create_symlink(entry.path(), link, ec);
    if (ec) return {ErrorCode::kInternal, link.string() + ": " + ec.message()};
  }
  std::ofstream out(dst / "config.json");
  out << cfg.dump(2) << "\n";
  if (!out) return {ErrorCode::kInternal, (dst / "config.json").string() + ": write failed"};
  return Status::Ok();
}

}  // namespace lamem::tabletop
