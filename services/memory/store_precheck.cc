#include "services/memory/store_precheck.h"

#include <sys/stat.h>

#include <ctime>
#include <filesystem>
#include <memory>

#include "services/memory/vault_store.h"

namespace lamem::memory {

Status PrecheckStore(const std::string& path, PrecheckResult* out) {
  *out = PrecheckResult{};
  struct stat st;
  if (::stat(path.c_str(), &st) != 0 || st.st_size == 0) return Status::Ok();  // new store
  std::unique_ptr<VaultStore> store;
  LAMEM_RETURN_IF_ERROR(VaultStore::OpenReadOnly(path, &store));
  std::vector<int64_t> ids;
  LAMEM_RETURN_IF_ERROR(store->ListEpisodes(&ids));
  for (int64_t id : store->MissingEpisodes()) ids.push_back(id);
  for (int64_t id : ids) {
    StoredEpisode e;
    Status s = store->LoadEpisode(id, &e);
    if (s.code() == ErrorCode::kCorruptData || s.code() == ErrorCode::kDataLost) out->damaged.emplace_back(id, s);
  }
  const bool log_damaged = store->commit_log_note().find("fails its checksum") != std::string::npos;
  store.reset();
  if (out->damaged.empty() && !log_damaged) return Status::Ok();
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", std::gmtime(&now));
  std::string dir = path + ".damaged-" + stamp;
  for (int n = 2; std::filesystem::exists(dir); ++n) dir = path + ".damaged-" + stamp + "-" + std::to_string(n);
  std::error_code ec;
  std::filesystem::create_directory(dir, ec);
  if (ec) return {ErrorCode::kUnavailable, "cannot keep a copy of the damaged store in " + dir + ": " + ec.message()};
  const std::string base = std::filesystem::path(path).filename().string();
  for (const char* suffix : {"", "-wal", "-shm", ".commits"}) {
    const std::string from = path + suffix;
    if (!std::filesystem::exists(from)) continue;
    std::filesystem::copy_file(from, dir + "/" + base + suffix, ec);
    if (ec) return {ErrorCode::kUnavailable, "cannot copy " + from + " to " + dir + ": " + ec.message()};
  }
  out->copy_dir = dir;
  return Status::Ok();
}

}  // namespace lamem::memory
