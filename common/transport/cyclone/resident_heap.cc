#include "common/transport/cyclone/resident_heap.h"

#include <cstdlib>
#include <cstring>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "common/log.h"

namespace lamem::transport::cyclone {

void KeepLargeBuffersResident() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if ((tunables && std::strstr(tunables, "glibc.malloc.")) || std::getenv("MALLOC_MMAP_THRESHOLD_") ||
        std::getenv("MALLOC_TRIM_THRESHOLD_")) {
      log::Get()->info("event=malloc_tuning action=skipped reason=user_tuned");
      return;
    }
    // 32 MiB is glibc's largest accepted mmap threshold on 64-bit hosts.
    const bool ok = mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 512 << 20) == 1;
    log::Get()->debug("event=malloc_tuning action=applied ok={}", ok);
  });
#endif
}

}  // namespace lamem::transport::cyclone
