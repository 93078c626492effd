#include "tools/lamem_inspect_vault.h"

#include <sqlite3.h>
#include <sys/stat.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>

#include "services/memory/vault.h"
#include "services/memory/vault_store.h"
#include "tools/lamem_inspect_cli.h"

namespace lamem::inspect {
namespace {

// Refuses what VaultStore::Open would modify or create: no file, an empty
// file, a database without the store's `meta` table or with tables of its own.
// A file SQLite cannot read at all is left to VaultStore::Open's error.
Status ProbeReadOnly(const std::string& path) {
  struct stat st;
  if (stat(path.c_str(), &st) != 0) return {ErrorCode::kNotFound, "vault store: no such file: " + path};
  if (!S_ISREG(st.st_mode)) return {ErrorCode::kInvalidArgument, "vault store: not a regular file: " + path};
  if (st.st_size == 0) return {ErrorCode::kCorruptData, "vault store: " + path + " is empty, not a lamem vault store"};
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return Status::Ok();  // let the store say why
  }
  std::set<std::string> tables;
  sqlite3_stmt* q = nullptr;
  const bool readable = sqlite3_prepare_v2(db, "SELECT name FROM sqlite_master WHERE type='table'", -1, &q,
                                           nullptr) == SQLITE_OK;
  while (readable && sqlite3_step(q) == SQLITE_ROW)
    tables.insert(reinterpret_cast<const char*>(sqlite3_column_text(q, 0)));
  sqlite3_finalize(q);
  sqlite3_close(db);
  if (!readable) return Status::Ok();  // not a database: the store's error says so
  const std::set<std::string> ours = {"meta", "episodes", "units", "replies"};
  for (const auto& t : tables)
    if (!ours.count(t))
      return {ErrorCode::kCorruptData, "vault store: " + path + " is not a lamem vault store (foreign table '" + t + "')"};
  // No tables but a commit log: a store whose -wal (holding every commit) is
  // gone; the store reports each lost episode from the log.
  if (!tables.count("meta") && stat((path + ".commits").c_str(), &st) != 0)
    return {ErrorCode::kCorruptData, "vault store: " + path + " is not a lamem vault store (no meta table)"};
  return Status::Ok();
}

VaultRows ToRows(const memory::VaultSnapshot& s) {
  VaultRows r;
  r.capacity = s.capacity;
  r.rows = s.rows;
  r.dim = s.dim;
  r.appended = s.appended;
  r.merges = s.merges;
  r.next_unit_id = s.next_unit_id;
  for (size_t i = 0; i < s.units.size(); ++i) {
    const auto& u = s.units[i];
    UnitRow row;
    row.unit_id = u.unit_id;
    row.first_step = u.first_step;
    row.last_step = u.last_step;
    row.merged_count = u.merged_count;
    double sq = 0;
    for (float k : u.key) sq += double(k) * k;
    row.key_norm = std::sqrt(sq);
    if (i + 1 < s.units.size()) {
      row.has_next = true;
      row.next_cosine = memory::Cosine(u.key.data(), s.units[i + 1].key.data(), s.dim);
    }
    r.units.push_back(row);
  }
  return r;
}

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

void FormatVault(std::ostringstream& out, const char* name, const VaultRows& v) {
  out << "  " << name << ": " << v.units.size() << "/" << v.capacity << " units, rows " << v.rows << ", dim "
      << v.dim << ", appended " << v.appended << ", merges " << v.merges << "\n";
  if (v.units.empty()) return;
  char line[160];
  std::snprintf(line, sizeof line, "    %6s  %-13s  %6s  %9s  %9s\n", "UNIT", "STEPS", "MERGED", "|KEY|", "COS(NEXT)");
  out << line;
  for (const auto& u : v.units) {
    const std::string steps = std::to_string(u.first_step) + "-" + std::to_string(u.last_step);
    std::snprintf(line, sizeof line, "    %6d  %-13s  %6d  %9s  %9s\n", u.unit_id, steps.c_str(), u.merged_count,
                  Fixed(u.key_norm, 4).c_str(), u.has_next ? Fixed(u.next_cosine, 4).c_str() : "-");
    out << line;
  }
}

Json VaultJson(const VaultRows& v) {
  Json units = Json::array();
  for (const auto& u : v.units) {
    Json j = {{"unit_id", u.unit_id}, {"first_step", u.first_step}, {"last_step", u.last_step},
              {"merged_count", u.merged_count}, {"key_norm", u.key_norm}};
    j["next_key_cosine"] = u.has_next ? Json(u.next_cosine) : Json(nullptr);
    units.push_back(std::move(j));
  }
  return {{"size", v.units.size()}, {"capacity", v.capacity}, {"rows", v.rows}, {"dim", v.dim},
          {"appended", v.appended}, {"merges", v.merges}, {"next_unit_id", v.next_unit_id}, {"units", units}};
}

struct Args {
  std::string path;
  int64_t episode = 0;
  bool have_episode = false;
  bool all = false;
  bool json = false;
};

int RunVault(const Args& a) {
  std::vector<EpisodeReport> eps;
  std::string note;
  Status s = LoadVaultReport(a.path, a.have_episode ? &a.episode : nullptr, &eps, &note);
  if (!s.ok()) {
    std::cerr << "lamem-inspect: " << s.ToString() << "\n";
    return 1;
  }
  if (a.json) std::cout << VaultReportJson(a.path, eps).dump(2) << "\n";
  else std::cout << FormatVaultReport(a.path, eps, a.have_episode || a.all);
  if (!note.empty()) std::cerr << "lamem-inspect: note: " << note << "\n";
  size_t damaged = 0;
  for (const auto& e : eps) damaged += e.damage.ok() ? 0 : 1;
  if (damaged == 0) return 0;
  std::cerr << "lamem-inspect: " << damaged << " of " << eps.size()
            << " episode(s) damaged; the memory service refuses them (docs/OPERATIONS.md \"Recover\")\n";
  return kExitDamaged;
}

}  // namespace

Status LoadVaultReport(const std::string& path, const int64_t* episode, std::vector<EpisodeReport>* out,
                       std::string* note) {
  LAMEM_RETURN_IF_ERROR(ProbeReadOnly(path));
  std::unique_ptr<memory::VaultStore> store;
  LAMEM_RETURN_IF_ERROR(memory::VaultStore::OpenReadOnly(path, &store));
  if (note) *note = store->commit_log_note();
  std::vector<int64_t> ids;
  if (episode) {
    ids.push_back(*episode);
  } else {
    LAMEM_RETURN_IF_ERROR(store->ListEpisodes(&ids));
    for (int64_t id : store->MissingEpisodes()) ids.push_back(id);
  }
  out->clear();
  for (int64_t id : ids) {
    memory::StoredEpisode e;
    Status st = store->LoadEpisode(id, &e);
    if (st.code() == ErrorCode::kCorruptData || st.code() == ErrorCode::kDataLost) {
      EpisodeReport r;
      r.episode_id = id;
      r.damage = st;
      out->push_back(std::move(r));
      continue;
    }
    LAMEM_RETURN_IF_ERROR(st);
    EpisodeReport r;
    r.episode_id = e.episode_id;
    r.open = e.open;
    r.last_step = e.last_written_step;
    r.seed = e.seed;
    r.instruction = e.instruction;
    r.short_vault = ToRows(e.short_vault);
    r.long_vault = ToRows(e.long_vault);
    out->push_back(std::move(r));
  }
  return Status::Ok();
}

std::string FormatVaultReport(const std::string& path, const std::vector<EpisodeReport>& eps, bool units) {
  std::ostringstream out;
  out << "store " << path << ": " << eps.size() << " episode(s)\n";
  for (const auto& e : eps) {
    if (!e.damage.ok()) {
      out << "episode " << e.episode_id << "  DAMAGED  " << e.damage.ToString() << "\n";
      continue;
    }
    out << "episode " << e.episode_id << "  " << (e.open ? "open" : "closed") << "  last step " << e.last_step
        << "  short " << e.short_vault.units.size() << "/" << e.short_vault.capacity << "  long "
        << e.long_vault.units.size() << "/" << e.long_vault.capacity << "  seed " << e.seed << "  instruction \""
        << e.instruction << "\"\n";
    if (!units) continue;
    FormatVault(out, "short-term vault", e.short_vault);
    FormatVault(out, "long-term vault", e.long_vault);
  }
  return out.str();
}

Json VaultReportJson(const std::string& path, const std::vector<EpisodeReport>& eps) {
  Json list = Json::array();
  for (const auto& e : eps)
    if (!e.damage.ok())
      list.push_back({{"episode_id", e.episode_id}, {"damaged", true},
                      {"code", ErrorCodeName(e.damage.code())}, {"error", e.damage.message()}});
    else
      list.push_back({{"episode_id", e.episode_id}, {"open", e.open}, {"last_step", e.last_step}, {"seed", e.seed},
                    {"instruction", e.instruction}, {"short", VaultJson(e.short_vault)},
                    {"long", VaultJson(e.long_vault)}});
  return {{"store", path}, {"episodes", list}};
}

void AddVaultCommand(CLI::App& app, Runner* run) {
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("vault", "show the vaults stored in a memory service's SQLite store");
  sub->add_option("store", a->path, "the store file (memory service data dir / vaults.db)")->required();
  auto* ep = sub->add_option("--episode", a->episode, "one episode, with every unit of both vaults");
  sub->add_flag("--all", a->all, "every unit of every episode (default: one line per episode)");
  sub->add_flag("--json", a->json, "JSON (always with units)");
  sub->callback([run, a, ep] {
    a->have_episode = ep->count() > 0;
    *run = [a] { return RunVault(*a); };
  });
}

}  // namespace lamem::inspect
