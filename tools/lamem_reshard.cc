// lamem-reshard: copies the memory service's vault stores from N shards to M.
//
// An episode lives in the store of shard ShardOf(episode_id, N)
// (services/memory/memory_service.h), so changing N moves episodes. This
// tool writes a fresh set of stores, <to>/vaults-shard<j>of<M>.db, each
// holding exactly the episodes ShardOf(id, M) == j, rows copied unchanged
// (episode headers, vault units, last replies). It never modifies the old
// stores: the operator stops every shard, runs this, points the new shards
// at <to>, and deletes the old directory once satisfied.
//
//   lamem-reshard --from var/memory --from-shards 2 --to var/memory-4 --shards 4
//
// Every old store is validated first with VaultStore::Open + LoadAll (a
// corrupt one is refused before anything is written) and every new store is
// re-read the same way afterwards; the episode counts must match.
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/memory/memory_service.h"
#include "services/memory/vault_store.h"

namespace {

using namespace lamem;

std::string StorePath(const std::string& dir, int i, int n) {
  return dir + "/vaults-shard" + std::to_string(i) + "of" + std::to_string(n) + ".db";
}

int Fail(const std::string& what) {
  std::fprintf(stderr, "lamem-reshard: %s\n", what.c_str());
  return 1;
}

// Opens and fully decodes a store (checksums and commit log included);
// returns its episode count or -1 (with *error). An old store is opened
// read-only (never modified); a new one read-write, which writes its commit log.
int CountValidated(const std::string& path, bool read_only, std::string* error) {
  std::unique_ptr<memory::VaultStore> store;
  std::vector<memory::StoredEpisode> all;
  Status s = read_only ? memory::VaultStore::OpenReadOnly(path, &store) : memory::VaultStore::Open(path, false, &store);
  if (s.ok()) s = store->LoadAll(&all);
  if (!s.ok()) {
    *error = path + ": " + s.ToString();
    return -1;
  }
  return static_cast<int>(all.size());
}

// SQL function lamem_shard(episode_id, M): the same hash the memory service uses.
void ShardFn(sqlite3_context* ctx, int, sqlite3_value** argv) {
  sqlite3_result_int(ctx, memory::ShardOf(sqlite3_value_int64(argv[0]), sqlite3_value_int(argv[1])));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lamem-reshard: redistribute memory vault stores from N shards to M (stop every shard first)"};
  std::string from, to;
  int from_shards = 1, shards = 1;
  app.add_option("--from", from, "data dir of the current shards")->required();
  app.add_option("--from-shards", from_shards, "current N (stores vaults-shard<i>of<N>.db)")->required()
      ->check(CLI::Range(1, 1024));
  app.add_option("--to", to, "new, empty data dir")->required();
  app.add_option("--shards", shards, "new M")->required()->check(CLI::Range(1, 1024));
  CLI11_PARSE(app, argc, argv);

  std::vector<std::string> sources;
  int total = 0;
  for (int i = 0; i < from_shards; ++i) {
    const std::string p = StorePath(from, i, from_shards);
    if (::access(p.c_str(), F_OK) != 0) {
      std::printf("note: %s does not exist (that shard never stored anything)\n", p.c_str());
      continue;
    }
    std::string error;
    int n = CountValidated(p, true, &error);
    if (n < 0) return Fail("refusing to reshard: " + error + " (a damaged or rolled-back episode: reset it, or move the store aside first)");
    std::printf("%s: %d episodes\n", p.c_str(), n);
    total += n;
    sources.push_back(p);
  }
  ::mkdir(to.c_str(), 0755);
  for (int j = 0; j < shards; ++j) {
    if (::access(StorePath(to, j, shards).c_str(), F_OK) == 0) {
      return Fail(StorePath(to, j, shards) + " already exists: --to must be a new directory");
    }
  }

  int written = 0;
  for (int j = 0; j < shards; ++j) {
    const std::string dst = StorePath(to, j, shards);
    {  // Creates the schema and format marker exactly as the service would.
      std::unique_ptr<memory::VaultStore> store;
      if (Status s = memory::VaultStore::Open(dst, false, &store); !s.ok()) return Fail(dst + ": " + s.ToString());
    }
    sqlite3* db = nullptr;
    if (sqlite3_open_v2(dst.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) return Fail("cannot open " + dst);
    sqlite3_create_function(db, "lamem_shard", 2, SQLITE_UTF8 | SQLITE_DETERMINISTIC, nullptr, ShardFn, nullptr,
                            nullptr);
    std::string sql = "BEGIN;";
    for (size_t k = 0; k < sources.size(); ++k) {
      const std::string alias = "src" + std::to_string(k);
      char* quoted = sqlite3_mprintf("%Q", sources[k].c_str());
      sql += "ATTACH " + std::string(quoted) + " AS " + alias + ";";
      sqlite3_free(quoted);
      for (const char* table : {"episodes", "units", "replies"}) {
        sql += std::string("INSERT INTO main.") + table + " SELECT * FROM " + alias + "." + table +
               " WHERE lamem_shard(episode_id, " + std::to_string(shards) + ") = " + std::to_string(j) + ";";
      }
    }
    sql += "COMMIT;";
    char* err = nullptr;
    if (sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
      std::string what = err ? err : "unknown error";
      sqlite3_free(err);
      sqlite3_close(db);
      return Fail(dst + ": copy failed: " + what + " (an episode in two old stores?)");
    }
    sqlite3_close(db);
    std::string error;
    int n = CountValidated(dst, false, &error);
    if (n < 0) return Fail("new store does not validate: " + error);
    std::printf("%s: %d episodes\n", dst.c_str(), n);
    written += n;
  }
  if (written != total) {
    return Fail("copied " + std::to_string(written) + " episodes but the old stores hold " + std::to_string(total));
  }
  std::printf("resharded %d episodes from %d to %d shards into %s; start the shards with --data-dir %s --shard j/%d\n",
              total, from_shards, shards, to.c_str(), to.c_str(), shards);
  return 0;
}
