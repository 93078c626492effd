#include "services/memory/commit_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

#include "common/crc32c.h"

namespace lamem::memory {
namespace {

constexpr size_t kRecord = 24;  // crc u32 | kind u8 | open u8 | pad u16 | episode i64 | step i32 | pad u32

template <class T>
void Put(std::string* s, size_t at, T v) {
  std::memcpy(&(*s)[at], &v, sizeof v);  // little-endian hosts only (as the store's float bytes)
}
template <class T>
T Get(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

Status WriteAll(int fd, const std::string& b, const std::string& path) {
  size_t done = 0;
  while (done < b.size()) {
    ssize_t n = ::write(fd, b.data() + done, b.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return {ErrorCode::kInternal, "commit log " + path + ": write: " + std::strerror(errno)};
    done += static_cast<size_t>(n);
  }
  return Status::Ok();
}

}  // namespace

CommitLog::~CommitLog() {
  if (fd_ >= 0) ::close(fd_);
}

std::string CommitLog::Encode(Kind kind, int64_t episode, int32_t step, bool open) {
  std::string r(kRecord, '\0');
  r[4] = static_cast<char>(kind);
  r[5] = open ? 1 : 0;
  Put<int64_t>(&r, 8, episode);
  Put<int32_t>(&r, 16, step);
  Put<uint32_t>(&r, 0, Crc32c(r.data() + 4, kRecord - 4));
  return r;
}

void CommitLog::Apply(Kind kind, int64_t episode, int32_t step, bool open) {
  CommitExpectation& e = expected_[episode];
  switch (kind) {
    case kSave:
      e.erased = false;
      e.last_written_step = step;
      e.open = open;
      if (step < 0) e.reply_step = -1;  // a start or a reset: no reply is owed yet
      break;
    case kReply:
      e.reply_step = step;
      break;
    case kErase:
      e = CommitExpectation{};
      e.erased = true;
      break;
  }
}

Status CommitLog::Open(const std::string& path, bool read_only, bool sync) {
  path_ = path;
  read_only_ = read_only;
  sync_ = sync;
  std::ifstream in(path, std::ios::binary);
  found_ = static_cast<bool>(in);
  if (found_) {
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t whole = bytes.size() / kRecord * kRecord;  // a torn tail: that append never finished
    for (size_t off = 0; off < whole; off += kRecord) {
      const char* p = bytes.data() + off;
      const auto kind = static_cast<Kind>(static_cast<uint8_t>(p[4]));
      if (Get<uint32_t>(p) != Crc32c(p + 4, kRecord - 4) || kind < kSave || kind > kErase) {
        damage_ = "record at byte " + std::to_string(off) + " of " + std::to_string(bytes.size()) +
                  " fails its checksum; later commits are not known";
        break;
      }
      Apply(kind, Get<int64_t>(p + 8), Get<int32_t>(p + 16), p[5] != 0);
    }
  }
  if (read_only_) return Status::Ok();
  // A damaged or torn log is replaced by what was read (Rewrite), so appends land on a clean record boundary.
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) return {ErrorCode::kUnavailable, "commit log " + path + ": " + std::strerror(errno)};
  return Status::Ok();
}

Status CommitLog::Append(Kind kind, int64_t episode, int32_t step, bool open) {
  Apply(kind, episode, step, open);
  if (read_only_ || fd_ < 0) return Status::Ok();
  LAMEM_RETURN_IF_ERROR(WriteAll(fd_, Encode(kind, episode, step, open), path_));
  if (sync_ && ::fdatasync(fd_) != 0) {
    return {ErrorCode::kInternal, "commit log " + path_ + ": fdatasync: " + std::strerror(errno)};
  }
  return Status::Ok();
}

Status CommitLog::RecordSave(int64_t episode, int32_t step, bool open) { return Append(kSave, episode, step, open); }
Status CommitLog::RecordReply(int64_t episode, int32_t step) { return Append(kReply, episode, step, true); }
Status CommitLog::RecordErase(int64_t episode) { return Append(kErase, episode, -1, false); }

Status CommitLog::Rewrite(const std::map<int64_t, CommitExpectation>& state) {
  if (read_only_) return {ErrorCode::kInternal, "commit log " + path_ + ": opened read-only"};
  std::string all;
  for (const auto& [id, e] : state) {
    if (e.erased) continue;
    all += Encode(kSave, id, e.last_written_step, e.open);
    all += Encode(kReply, id, e.reply_step, true);
  }
  const std::string tmp = path_ + ".tmp";
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return {ErrorCode::kUnavailable, "commit log " + tmp + ": " + std::strerror(errno)};
  Status s = WriteAll(fd, all, tmp);
  if (s.ok() && ::fsync(fd) != 0) s = {ErrorCode::kInternal, "commit log " + tmp + ": fsync: " + std::strerror(errno)};
  ::close(fd);
  if (!s.ok()) return s;
  if (::rename(tmp.c_str(), path_.c_str()) != 0) {
    return {ErrorCode::kInternal, "commit log " + path_ + ": rename: " + std::strerror(errno)};
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0) return {ErrorCode::kUnavailable, "commit log " + path_ + ": " + std::strerror(errno)};
  expected_ = state;
  for (auto it = expected_.begin(); it != expected_.end();) it = it->second.erased ? expected_.erase(it) : std::next(it);
  damage_.clear();
  found_ = true;
  return Status::Ok();
}

}  // namespace lamem::memory
