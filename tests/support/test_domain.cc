#include "tests/support/test_domain.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <random>
#include <stdexcept>
#include <string>

namespace lamem::testing {

uint32_t ClaimTestDomain() {
  static std::once_flag once;
  static uint32_t domain = 0;
  std::call_once(once, [] {
    const std::string dir = "/tmp/lamem-test-domains";
    ::mkdir(dir.c_str(), 0777);
    // Start at a random id so concurrent claimers rarely contend. Not the pid
    // alone: runs in containers with their own /tmp but a shared loopback
    // cannot see each other's locks and number their processes alike, so a
    // pid-derived start tends to put them on the same id. (A CI run once had
    // inspect_test's echo read pipeline_test's vault state; this is the
    // likeliest way two processes got one domain.)
    const uint32_t span = kLastTestDomain - kFirstTestDomain + 1;
    std::random_device entropy;
    const uint32_t start = (entropy() ^ static_cast<uint32_t>(::getpid())) % span;
    for (uint32_t i = 0; i < span; ++i) {
      uint32_t id = kFirstTestDomain + (start + i) % span;
      std::string path = dir + "/" + std::to_string(id);
      int fd = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (::flock(fd, LOCK_EX | LOCK_NB) == 0) {
        domain = id;  // fd stays open (and locked) until exit
        return;
      }
      ::close(fd);
    }
    throw std::runtime_error("no free DDS test domain in /tmp/lamem-test-domains");
  });
  return domain;
}

}  // namespace lamem::testing
