#include "common/domain_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace lamem {

int ClaimFreeDomain(const std::string& dir, uint32_t first, uint32_t last, std::string* error) {
  if (::mkdir(dir.c_str(), 0777) != 0 && errno != EEXIST) {
    *error = "cannot create " + dir + ": " + std::strerror(errno);
    return -1;
  }
  ::chmod(dir.c_str(), 0777);  // shared by every user's launches
  for (uint32_t id = first; id <= last; ++id) {
    const std::string path = dir + "/" + std::to_string(id);
    int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
    if (fd < 0) continue;
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) return static_cast<int>(id);  // fd stays open: the claim
    ::close(fd);
  }
  *error = "every DDS domain " + std::to_string(first) + "-" + std::to_string(last) + " is held (locks in " + dir +
           "); pass --domain N";
  return -1;
}

}  // namespace lamem
